# amaranth: UnusedElaboratable=no
"""Both controllers hold to the contract (`hdl.contract`): each design's Component has the
contract's signature at the design's widths (and connects to its flipped interface), the ports
other than the readback word are the same on both, the readback latency and address map are the
design's; and, Verilated and given the same frames, the lane controller and the sequencer give
the same motor stream as the golden model, every tick in the cycles the design accounts for,
and the same telemetry through the readback port."""

from __future__ import annotations

import ctypes
import random
from dataclasses import replace

import numpy as np
import pytest
from amaranth.hdl import Fragment, Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from hdl import contract
from hdl.consts import bits_for
from hdl.controller import REGION
from hdl.designs import LaneDesign, SequencerDesign
from hdl.link import BoardLink
from hdl.link import protocol as P
from hdl.schedule import live_counts
from model.params import DEFAULT, paper_protocol

pytestmark = pytest.mark.xdist_group("test_contract")

DESIGNS = [LaneDesign(), LaneDesign(lanes=4), LaneDesign(params=paper_protocol(), seed=3),
           SequencerDesign(), SequencerDesign(ram="ice40"), SequencerDesign(seed=5)]
STREAM_TICKS = 8000         # the default parameters' first movement: tick 7534 of this stream
TELEMETRY = [item for f in P.RESPONSE_FIELDS for item in f.items]


@pytest.mark.parametrize("design", DESIGNS, ids=repr)
def test_component_has_the_contract_signature(design):
    ctl = design.build()
    sig = design.signature
    assert ctl.signature == sig
    assert ctl.signature.flip() == sig.flip()
    assert ctl.signature != sig.flip()
    inputs = {*contract.FRAME_PORTS, "tick", "rb_addr"}
    assert {n for n, m in sig.members.items() if m.flow == In} == inputs
    assert {n for n, m in sig.members.items() if m.flow == Out} == {
        "busy", "done", "overrun", "motor", "rb_data"}
    assert all(sig.flip().members[n].flow == Out for n in inputs)
    # the flipped interface (what drives a controller: the link, a testbench) connects to it
    m = Module()
    m.submodules.controller = ctl
    wiring.connect(m, ctl, sig.flip().create())
    Fragment.get(m, None)
    # every distance the link's parser passes on fits the distance ports
    assert design.distance_bits >= bits_for(design.fixed.d_max_mm)
    assert ctl.rb_latency == design.rb_latency == contract.RB_LATENCY


def test_a_different_port_is_not_the_contract():
    design = LaneDesign()
    sig = design.signature
    assert sig != replace(design, clock_bits=design.clock_bits + 40).signature
    wider = contract.signature(distance_bits=design.distance_bits + 1,
                               rb_addr_bits=design.rb_addr_bits,
                               rb_data_bits=design.rb_data_bits)
    ctl = design.build()
    assert ctl.signature != wider
    m = Module()
    m.submodules.controller = ctl
    with pytest.raises(wiring.ConnectionError):
        wiring.connect(m, ctl, wider.flip().create())
    Fragment.get(m, None)


def test_the_designs_share_every_port_but_the_readback_word():
    lane, seq = LaneDesign().signature.members, SequencerDesign().signature.members
    assert {n: m for n, m in lane.items() if n != "rb_data"} == {
        n: m for n, m in seq.items() if n != "rb_data"}


@pytest.mark.parametrize("design", [LaneDesign(lanes=2), SequencerDesign()], ids=repr)
def test_readback_map_is_the_components(design):
    ctl = design.build()
    Fragment.get(ctl, None)
    for name, index in TELEMETRY:
        addr = design.rb_address(name, index)
        assert addr == ctl.rb_address(name, index)
        assert 0 <= addr < 1 << design.rb_addr_bits


def test_bad_designs():
    with pytest.raises(TypeError, match="params"):
        SequencerDesign(params=None)
    with pytest.raises(ValueError, match="seed"):
        SequencerDesign(seed=-2)
    with pytest.raises(ValueError, match="'spram'"):
        SequencerDesign(ram="spram")
    with pytest.raises(ValueError, match="lanes"):
        LaneDesign(lanes=3)
    with pytest.raises(ValueError, match="clock_bits"):
        LaneDesign(clock_bits=0)
    with pytest.raises(TypeError, match="design"):
        BoardLink(design=DEFAULT, clk_hz=12_000_000)
    with pytest.raises(TypeError, match="ControllerDesign"):
        contract.ControllerDesign()


class Verilated:
    """A design's Verilated library (`hdl.verilated.build`), driven through its C harness."""

    def __init__(self, design):
        from hdl.verilated.build import build_library
        from hdl.verilated.rtl import _load
        self.design = design
        self.lib = _load(build_library(design=design, quiet=True).path)
        self.h = ctypes.c_void_p(self.lib.snn_new())
        assert self.lib.snn_reset(self.h, 10 ** 6) > 0

    def __del__(self):
        self.lib.snn_free(self.h)

    def run(self, mm, sonar, follow, n):
        motor, cycles = np.zeros(n, np.uint8), np.zeros(n, np.uint32)
        rc = self.lib.snn_run(self.h, *mm, sonar, follow, 0, n,
                              motor.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)),
                              cycles.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
                              None, 0, None, 4 * self.design.max_cycles_per_tick)
        assert rc == 0, f"harness error {rc}"
        return motor, cycles

    def readback(self, items) -> list[int]:
        """The values of (region, index) items: the readback protocol's words, the signed
        regions' sign-extended from the design's word width."""
        addrs = np.array([self.design.rb_address(n, i) for n, i in items], np.uint32)
        out = np.zeros(addrs.size, np.uint64)
        self.lib.snn_read(self.h, addrs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
                          addrs.size, out.ctypes.data_as(ctypes.POINTER(ctypes.c_uint64)))
        w = self.design.rb_data_bits
        return [int(v) - (1 << w) if REGION[n].signed and int(v) >> (w - 1) else int(v)
                for (n, _), v in zip(items, out)]


def test_equal_motor_streams_on_the_same_frames():
    from cocotb_tests.stimulus import random_frames
    from model.controller import GoldenController
    from model.frame import SensorFrame
    from hdl.verilated.build import DEFAULT_DESIGN
    designs = (DEFAULT_DESIGN, SequencerDesign(params=DEFAULT_DESIGN.params,
                                               seed=DEFAULT_DESIGN.seed))
    rtl = [Verilated(d) for d in designs]
    golden = GoldenController(params=DEFAULT_DESIGN.params, seed=DEFAULT_DESIGN.seed)
    streams = [[] for _ in rtl]
    want, wrong_cycles, ticks = [], [], 0
    for step, mm, sonar, follow in random_frames(random.Random(1), golden.fixed.d_max_mm):
        step = min(step, STREAM_TICKS - ticks)
        expected = []                   # each tick's cycles, from the live counts at its start
        for _ in range(step):
            counts = live_counts(golden.state)
            expected.append([d.cycles_per_tick(*counts) for d in designs])
            want.append(int(golden.run(SensorFrame(*(d / 1000 for d in mm), sonar, follow), 1)))
        for k, r in enumerate(rtl):
            motor, cycles = r.run(mm, sonar, follow, step)
            streams[k] += motor.tolist()
            wrong_cycles += [(ticks + t, designs[k].tag, int(c), e[k])
                             for t, (c, e) in enumerate(zip(cycles, expected)) if c != e[k]]
        ticks += step
        if ticks == STREAM_TICKS:
            break
    assert streams[0] == streams[1] == want
    assert any(want), "the stream has no movement: it tests nothing but the stop"
    assert not wrong_cycles, wrong_cycles[:5]
    assert rtl[0].readback(TELEMETRY) == rtl[1].readback(TELEMETRY)
