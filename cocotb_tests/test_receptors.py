# amaranth: UnusedElaboratable=no
"""ReceptorBank against `model.golden.receptors.periods` + `model.blocks.receptors.advance`
(with the golden constants: phase_eps = 0): thousands of ticks with frames changing at random, idle cycles
between ticks; the spike bits and the five phases are compared after every tick.

Two configurations, one build each: the controller's (ISIs 160-200 ms) and a short-period one
(ISIs of 1-2.4 ms) in which a period can shrink below half the phase, so that the restart
branch of `advance` (`ph - period >= period -> 0`) is exercised; with the default periods that
branch cannot be reached (phase < 10000 + 50 < 2 x 8000)."""

from __future__ import annotations

import os
import random
from dataclasses import replace

import cocotb
import numpy as np
import pytest
from cocotb.triggers import FallingEdge

from hdl.receptors import N_RECEPTORS, ReceptorBank
from hdl.verilated.cocotb_runner import Tb, run_cocotb, stimulus_seed
from model import golden
from model.blocks import receptors as receptor_blocks
from model.controller import GoldenController
from model.fixed import derive
from model.frame import N_SONARS
from model.params import DEFAULT, ReceptorParams

CONFIGS = {
    "default": (DEFAULT, 40_000),
    "short": (replace(DEFAULT, receptors=ReceptorParams(
        isi_at_zero_ms=1.0, orient_isi_ms=(1.0, 1.5, 2.4), decision_isi_ms=(1.2, 2.0))), 8_000),
}


def config():
    return CONFIGS[os.environ.get("SNN_RECEPTOR_CONFIG", "default")]


def frames(rng: random.Random, d_max: int, n_ticks: int):
    """(ticks, frame) segments: mostly long holds, some one-tick flickers; distances at the
    ends of the range and a few above it (clamped by the hardware and by encode())."""
    def distance():
        r = rng.random()
        if r < 0.1:
            return rng.choice((0, 1, d_max - 1, d_max))
        if r < 0.13:
            return rng.randrange(d_max + 1, 1 << d_max.bit_length())
        return rng.randrange(d_max + 1)
    t = 0
    while t < n_ticks:
        hold = 1 if rng.random() < 0.2 else rng.randrange(1, 600)
        yield hold, (distance(), distance(), distance(), rng.randrange(N_SONARS),
                     rng.randrange(2))
        t += hold


@cocotb.test()
async def spike_trains(dut):
    params, n_ticks = config()
    ctrl = GoldenController(params=params)
    fx, C = ctrl.fixed, ctrl.consts
    bank = ReceptorBank(fixed=fx)
    pb = bank.phase_bits
    tb = Tb(dut)
    dut.tick.value = 0
    await tb.start()
    rng = random.Random(stimulus_seed())
    # stimulus: one entry per cycle, (tick, frame); ticks about 9 cycles in 10
    schedule = []
    for hold, frame in frames(rng, fx.d_max_mm, n_ticks):
        for _ in range(hold):
            while rng.random() < 0.1:
                schedule.append((0, frame))
            schedule.append((1, frame))
    # golden: the kernel's per-tick receptor step, the frame as GoldenController.encode clamps it
    phase = np.zeros(N_RECEPTORS, np.int64)
    expected = []
    restarts = 0
    for tick, f in schedule:
        if not tick:
            continue
        enc = np.array([min(d, fx.d_max_mm) for d in f[:3]] + list(f[3:]), np.int64)
        periods = golden.receptors.periods(enc, C)
        before = phase.copy()
        spikes = [int(receptor_blocks.advance(phase, r, periods[r], C))
                  for r in range(N_RECEPTORS)]
        restarts += sum(1 for r in range(N_RECEPTORS) if spikes[r] and phase[r] == 0
                        and before[r] + C.phase_step - periods[r] != 0)
        expected.append((tuple(spikes), tuple(int(p) for p in phase)))
    # drive one cycle per entry, read the tick's result the cycle after
    got = []
    last = None
    for tick, f in schedule + [(0, schedule[-1][1])]:
        await FallingEdge(dut.clk)
        if tb.get("spikes_valid"):
            s, ph = tb.get("spikes"), tb.get("phase")
            got.append((tuple((s >> r) & 1 for r in range(N_RECEPTORS)),
                        tuple((ph >> (pb * r)) & ((1 << pb) - 1) for r in range(N_RECEPTORS))))
        if f != last:
            tb.drive({"d_left": f[0], "d_front": f[1], "d_right": f[2], "closest_sonar": f[3],
                      "follow": f[4]})
            last = f
        tb.set("tick", tick)
    await FallingEdge(dut.clk)
    assert len(got) == len(expected), f"{len(expected)} ticks, {len(got)} results"
    bad = 0
    for i, (g, e) in enumerate(zip(got, expected)):
        if g != e:
            bad += 1
            if bad <= 10:
                dut._log.error(f"tick {i}: rtl {g} golden {e}")
    counts = [sum(e[0][r] for e in expected) for r in range(N_RECEPTORS)]
    n_frames = len({f for _, f in schedule})
    dut._log.info(f"{len(expected)} ticks in {len(schedule)} cycles, {n_frames} frames, "
                  f"spikes per receptor {counts}, {restarts} restarts, {bad} mismatches")
    assert min(counts) > 10
    if params is not DEFAULT:
        assert restarts > 0, "the restart branch of advance was not exercised"
    assert bad == 0


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_receptor_bank(name):
    params, _ = CONFIGS[name]
    run_cocotb(ReceptorBank(fixed=derive(params)), name=f"receptor_bank_{name}",
               test_module="cocotb_tests.test_receptors",
               extra_env={"SNN_RECEPTOR_CONFIG": name})


def test_receptor_bank_parameters():
    with pytest.raises(TypeError, match="FixedParams"):
        ReceptorBank(fixed=DEFAULT)
    fx = derive()
    bank = ReceptorBank(fixed=fx)
    longest = max(fx.phase_at_zero + fx.phase_per_mm * fx.d_max_mm, *fx.orient_phase,
                  *fx.decision_phase)
    assert bank.distance_bits == fx.d_max_mm.bit_length()
    assert bank.phase_bits == int(longest - 1 + fx.phase_step).bit_length()
