# amaranth: UnusedElaboratable=no
"""SynapseUnit against `model.golden.synapse.step`: corners, random vectors, closed-loop terminals.

Every output of every vector is compared (x, y, U1 and the tag); mismatches are counted and the
count must be 0. Run: `make cocotb` or `pytest cocotb_tests/test_synapse.py`."""

from __future__ import annotations

import random

import cocotb
import pytest

from hdl.synapse import SynapseUnit
from hdl.verilated.cocotb_runner import Tb, loop, run_cocotb, stimulus_seed, stream
from model import golden
from model.controller import GoldenController
from model.fixed import ONE, derive

TAG_WIDTH = 8
N_RANDOM = 4000
N_LOOP_CYCLES = 8000
OUTPUTS = ("o_x", "o_y", "o_u", "o_tag")


def make_dut() -> SynapseUnit:
    return SynapseUnit(fixed=derive(), tag_width=TAG_WIDTH)


def class_table():
    return GoldenController().class_table


def golden_step(K, x, y, u, sp, c):
    return tuple(int(v) for v in golden.synapse.step(x, y, u, sp, c, K))


def vector(x, y, u, sp, c, tag):
    return {"i_x": x, "i_y": y, "i_u": u, "i_sp": sp, "i_cls": c, "i_tag": tag}


def corner_states():
    """(x, y, U1) at the edges of the invariant 0 <= x, y, U1; x + y <= ONE; y, U1 < ONE."""
    top = ONE - 1
    return [(ONE, 0, 0), (ONE, 0, top), (0, 0, 0), (0, top, 0), (0, top, top), (1, top, top),
            (0, 0, top), (1, 0, 1), (top, 1, 1), (ONE // 2, ONE // 2, ONE // 2),
            (ONE - 2, 1, top), (1, 1, 0), (2, ONE - 2, 1)]


def random_state(rng: random.Random):
    edge = (0, 1, 2, ONE - 2, ONE - 1, ONE)
    x = rng.choice(edge) if rng.random() < 0.1 else rng.randrange(ONE + 1)
    room = min(ONE - x, ONE - 1)
    y = rng.choice((0, room, min(1, room))) if rng.random() < 0.1 else rng.randrange(room + 1)
    u = rng.choice((0, 1, ONE - 1)) if rng.random() < 0.1 else rng.randrange(ONE)
    return x, y, u


def compare(log, got, expected, inputs, what):
    bad = 0
    for i, (g, e) in enumerate(zip(got, expected)):
        if (g["o_x"], g["o_y"], g["o_u"], g["o_tag"]) != e:
            bad += 1
            if bad <= 10:
                log.error(f"{what} #{i}: in {inputs[i]} rtl {g} golden {e}")
    return bad


@cocotb.test()
async def corners_and_random(dut):
    """Every class x spike x corner state, then N_RANDOM random vectors, with idle gaps."""
    tb = Tb(dut)
    dut.i_valid.value = 0
    await tb.start()
    K = class_table()
    n_cls = K.shape[0]
    rng = random.Random(stimulus_seed())
    cases = [(x, y, u, sp, c) for c in range(n_cls) for sp in (0, 1)
             for (x, y, u) in corner_states()]
    for _ in range(N_RANDOM):
        x, y, u = random_state(rng)
        cases.append((x, y, u, int(rng.random() < 0.5), rng.randrange(n_cls)))
    vectors, expected = [], []
    for i, (x, y, u, sp, c) in enumerate(cases):
        tag = i % (1 << TAG_WIDTH)
        vectors.append(vector(x, y, u, sp, c, tag))
        expected.append(golden_step(K, x, y, u, sp, c) + (tag,))
    # idle cycles sprinkled in: the pipeline must not care
    stimulus = []
    for v in vectors:
        if rng.random() < 0.05:
            stimulus.append(None)
        stimulus.append(v)
    got = await stream(tb, stimulus, outputs=OUTPUTS, latency=SynapseUnit.LATENCY)
    assert len(got) == len(expected)
    bad = compare(dut._log, got, expected, vectors, "vector")
    dut._log.info(f"{len(expected)} vectors ({len(cases) - N_RANDOM} corner), {bad} mismatches")
    assert bad == 0


@cocotb.test()
async def closed_loop_terminals(dut):
    """LATENCY interleaved terminals, each output fed back as the next input: realistic state
    trajectories from rest, back-to-back spikes, periodic and random trains, every class."""
    tb = Tb(dut)
    dut.i_valid.value = 0
    await tb.start()
    K = class_table()
    n_cls = K.shape[0]
    rng = random.Random(stimulus_seed() + 1)
    lat = SynapseUnit.LATENCY
    slots = [None] * lat
    expect = [None] * lat
    stats = {"bad": 0, "n": 0, "spikes": 0}
    terminal_id = [0]

    def new_terminal():
        c = terminal_id[0] % n_cls
        kind = (terminal_id[0] // n_cls) % 4   # 0 every tick, 1 periodic, 2 random, 3 bursts
        terminal_id[0] += 1
        return {"cls": c, "kind": kind, "period": rng.randrange(2, 40), "p": rng.random() * 0.3,
                "state": (ONE, 0, 0), "age": 0}

    def spike(term):
        k, a = term["kind"], term["age"]
        if k == 0:
            return 1
        if k == 1:
            return int(a % term["period"] == 0)
        if k == 2:
            return int(rng.random() < term["p"])
        return int((a // 50) % 2 == 0 and a % 3 == 0)

    def step(slot, n, out):
        term = slots[slot]
        if out is not None:
            got = (out["o_x"], out["o_y"], out["o_u"], out["o_tag"])
            stats["n"] += 1
            if got != expect[slot]:
                stats["bad"] += 1
                if stats["bad"] <= 10:
                    dut._log.error(f"slot {slot} step {n}: rtl {got} golden {expect[slot]}")
            term["state"] = got[:3]           # the hardware's own result is the next state
        if term is None or term["age"] >= 400:
            term = slots[slot] = new_terminal()
        sp = spike(term)
        stats["spikes"] += sp
        x, y, u = term["state"]
        tag = (slot + lat * n) % (1 << TAG_WIDTH)
        expect[slot] = golden_step(K, x, y, u, sp, term["cls"]) + (tag,)
        term["age"] += 1
        return vector(x, y, u, sp, term["cls"], tag)

    n_out = await loop(tb, step, n_cycles=N_LOOP_CYCLES, outputs=OUTPUTS, latency=lat)
    dut._log.info(f"{n_out} closed-loop steps over {terminal_id[0]} terminals, "
                  f"{stats['spikes']} spikes, {stats['bad']} mismatches")
    assert n_out == N_LOOP_CYCLES and stats["n"] == N_LOOP_CYCLES
    assert stats["bad"] == 0


def test_synapse_unit():
    run_cocotb(make_dut(), name="synapse_unit", test_module="cocotb_tests.test_synapse",
               min_tests=2)


def test_synapse_unit_parameters():
    """Construction-time validation, and the tag-less variant elaborates."""
    from amaranth.back import verilog
    verilog.convert(SynapseUnit(fixed=derive()), name="synapse_notag")
    with pytest.raises(TypeError, match="FixedParams"):
        SynapseUnit(fixed=None)
    with pytest.raises(ValueError, match="tag_width"):
        SynapseUnit(fixed=derive(), tag_width=-1)
    from model.params import DEFAULT
    with pytest.raises(ValueError, match="u_se"):       # y = U_SE x would reach 1.0
        SynapseUnit(fixed=derive(DEFAULT.with_synapse("layer5", u_se=1.0)))
