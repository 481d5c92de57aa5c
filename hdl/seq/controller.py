"""`SequencerController`: the whole controller as the sequencer program on the sequencer core.

The controller contract's ports and tick semantics (`hdl.contract`), the lane controller's, for
parts too small for it (the iCE40UP5K): the golden kernel's tick is `hdl.seq.program`, run by
`hdl.seq.core.SequencerCore` one instruction per cycle on one datapath. A tick takes the same
number of cycles whatever the network has grown to: `cycles_per_tick`.
"""

from __future__ import annotations

from amaranth.hdl import Module
from amaranth.lib import wiring

from model.fixed import FixedParams

from .. import contract
from . import isa
from .core import FRAME_WIDTHS, RAM_KINDS, SequencerCore
from .layout import RAM_ARRAYS, Layout
from .program import build

__all__ = ["SequencerController", "cycles_per_tick", "tick_cycles", "rb_address"]

# the lane controller's readback indices of the 2-D arrays (hdl.controller.Region)
_BY_MOVEMENT = ("ase", "epoch", "cut", "r_prev", "v_prev")
# the core's readback, then a register (`SequencerController.elaborate`)
assert SequencerCore.RB_LATENCY + 1 == contract.RB_LATENCY
# the core's frame ports take the contract's
assert tuple(FRAME_WIDTHS) == contract.FRAME_PORTS
assert FRAME_WIDTHS["closest_sonar"] == contract.SONAR_BITS
assert FRAME_WIDTHS["follow"] == FRAME_WIDTHS["vetoed"] == 1


def cycles_per_tick(*, fixed: FixedParams, seed: int = 0) -> int:
    """Request cycle to ``done`` cycle of every tick of the sequencer controller for these
    parameters: the program's slots and the core's pipeline (`SequencerCore.DONE_DELAY`)."""
    program, _ = build(fixed=fixed, seed=seed)
    return tick_cycles(program)


def tick_cycles(program) -> int:
    """`cycles_per_tick` of a built program (`hdl.seq.program.build`)."""
    return program.slots["tick"] + SequencerCore.DONE_DELAY


def rb_address(layout: Layout, name: str, index: int) -> int:
    """The address in ``layout`` of golden state variable ``name`` at the lane controller's
    readback index (`hdl.controller.Region`: flat row-major, ``j << 2 | m`` for the (layer-4
    neuron, movement) arrays, ``n << 1 | i`` for n_in), so that the link's telemetry
    (`hdl.link.responder.script`) reads the same variables on either controller."""
    if name not in RAM_ARRAYS:
        raise ValueError(f"unknown state variable {name!r}")
    shape = RAM_ARRAYS[name]
    if name in _BY_MOVEMENT:
        golden = (index >> 2, index & 3)
    elif name == "n_in":
        golden = (index >> 1, index & 1)
    elif len(shape) == 2:
        golden = divmod(index, shape[1])
    else:
        golden = (index,)
    return layout.address(name, *golden)


class SequencerController(wiring.Component):
    """The SNN controller on the sequencer core, bit-exact to `model.kernel` tick by tick.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`; turn epochs of their own are refused (`program.build`).
    seed : int
        The controller seed (the movement orders), as `GoldenController(seed=seed)`.
    ram : "generic" or "ice40"
        The core's data RAM (`SequencerCore`): a memory for simulation, or the iCE40UP5K's
        SB_SPRAM256KA blocks.

    Members
    -------
    tick : In(1)
        Request one tick in a cycle where ``busy`` is low; the frame inputs are sampled in that
        cycle. A request while busy is ignored and sets ``overrun``.
    d_left, d_front, d_right : In(11)
        Laser-region minima, whole mm; above d_max_mm they are clamped (by the program).
    closest_sonar : In(4)
    follow : In(1)
        0 follow left, 1 right.
    vetoed : In(1)
        The last command was not driven as commanded (`model.frame.SensorFrame.vetoed`): the
        running learning movement's epoch ends unscored (`model.blocks.learning.step`). A host
        raises it with the first tick of a frame only.
    busy : Out(1)
        A tick (or the init run after reset) is running.
    done : Out(1)
        One-cycle strobe, `cycles_per_tick` cycles after the request: the tick is committed.
    overrun : Out(1)
        Sticky until reset: a tick was requested while busy.
    motor : Out(3)
        The command of the last tick: bit 0 forward, 1 left, 2 right.
    rb_addr : In(isa.ADDR_BITS)
        Readback: a data-memory address (`rb_address`), valid while not busy.
    rb_data : Out(isa.WORD)
        The addressed word (two's complement), `rb_latency` = 2 cycles later: the core's
        readback and a register: the contract's latency (`hdl.contract.RB_LATENCY`),
        so the link and the Verilator harness serve both.
    """

    def __init__(self, *, fixed: FixedParams, seed: int = 0, ram: str = "generic"):
        if not isinstance(fixed, FixedParams):
            raise TypeError(f"fixed must be a model.fixed.FixedParams, not {fixed!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        if ram not in RAM_KINDS:
            raise ValueError(f"ram must be one of {RAM_KINDS}, not {ram!r}")
        self._fixed, self._seed, self._ram = fixed, seed, ram
        self._program, self._layout = build(fixed=fixed, seed=seed)
        ports = contract.signature(distance_bits=FRAME_WIDTHS["d_left"],
                                   rb_addr_bits=isa.ADDR_BITS, rb_data_bits=isa.WORD).members
        # the frame's ports first: the order of the ports in the Verilog module
        super().__init__({name: ports[name] for name in dict.fromkeys((*FRAME_WIDTHS, *ports))})

    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    @property
    def seed(self) -> int:
        return self._seed

    @property
    def program(self):
        return self._program

    @property
    def layout(self) -> Layout:
        return self._layout

    @property
    def cycles_per_tick(self) -> int:
        """Request cycle to ``done`` cycle of every tick (`cycles_per_tick`)."""
        return tick_cycles(self._program)

    @property
    def rb_latency(self) -> int:
        return contract.RB_LATENCY

    @property
    def rb_width(self) -> int:
        return isa.WORD

    def rb_address(self, name: str, index: int) -> int:
        """`rb_address` in this controller's layout."""
        return rb_address(self._layout, name, index)

    def elaborate(self, platform):
        m = Module()
        m.submodules.core = core = SequencerCore(
            program=self._program.words, rom=self._layout.rom_words,
            tick_entry=self._program.entries["tick"], ram=self._ram)
        for name in (*FRAME_WIDTHS, "tick", "rb_addr"):
            m.d.comb += getattr(core, name).eq(getattr(self, name))
        for name in ("busy", "done", "overrun", "motor"):
            m.d.comb += getattr(self, name).eq(getattr(core, name))
        m.d.sync += self.rb_data.eq(core.rb_data)
        return m
