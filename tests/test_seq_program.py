"""The sequencer's controller program (`hdl.seq.program`) against the golden model, tick by tick.

The program runs on the instruction set's reference interpreter (`isa.Machine`, which also
checks the timing contract on every slot) for a short stream and on its compiled twin
(`hdl.seq.fast.FastMachine`) for long ones, in the four configurations of the lane
controller's regressions (`cocotb_tests.stimulus.CONFIGS`) and on their frame streams.
Every golden state array the layout holds is compared (`Layout.state`), with the motor command
of every tick."""

from __future__ import annotations

import random
from dataclasses import replace

import pytest

from cocotb_tests.stimulus import CONFIGS, SEED, random_frames
from hdl.seq import isa
from hdl.seq.fast import FastMachine
from hdl.seq.program import build
from model.controller import GoldenController
from model.fixed import derive
from model.frame import SensorFrame
from model.params import DEFAULT

STREAM_TICKS = {"default": 20000, "learning_stress": 15000, "variants": 25000,
                "variants_boundary": 10000}
COMPARE_EVERY = 10


def _frames(n_ticks: int, d_max: int, seed: int = 1):
    """One (mm, sonar, follow) per tick from the lane controller's random stream."""
    out = []
    for step, mm, sonar, follow in random_frames(random.Random(seed), d_max):
        out.extend([(mm, sonar, follow)] * step)
        if len(out) >= n_ticks:
            return out[:n_ticks]


def _golden_frame(g: GoldenController, mm, sonar, follow) -> SensorFrame:
    return SensorFrame(*(d / 1000.0 for d in mm), sonar, follow)


def _compare(layout, machine, g: GoldenController) -> list[str]:
    """Where the machine's state arrays and the golden model's differ (`Layout.diff`)."""
    return [str(d) for d in layout.diff(machine.ram[:layout.ram_used], g.state, g.hold)]


def _run(machine_cls, config: str, n_ticks: int, every: int):
    params = CONFIGS[config]
    program, layout = build(fixed=derive(params), seed=SEED)
    m = machine_cls(program.words, layout.rom_words)
    assert m.run(program.entries["init"]) == program.slots["init"]
    g = GoldenController(params=params, seed=SEED)
    assert _compare(layout, m, g) == []
    for t, (mm, sonar, follow) in enumerate(_frames(n_ticks, g.fixed.d_max_mm)):
        for port, v in zip(isa.IN_PORTS, (*mm, sonar, follow)):
            m.ports[port] = v
        move = int(g.tick(_golden_frame(g, mm, sonar, follow)))
        assert m.run(program.entries["tick"]) == program.slots["tick"]
        assert m.out["motor"] == move, f"tick {t}: motor {m.out['motor']}, golden {move}"
        if t % every == 0 or t == n_ticks - 1:
            assert _compare(layout, m, g) == [], f"tick {t}"
    return g


def test_reference_interpreter_equals_golden():
    """isa.Machine: the timing contract holds on every slot, the state equals every tick."""
    _run(isa.Machine, "default", 40, 1)


@pytest.mark.parametrize("config", sorted(STREAM_TICKS))
def test_program_equals_golden(config):
    g = _run(FastMachine, config, STREAM_TICKS[config], COMPARE_EVERY)
    S = g.state
    assert S.cnt2.sum() > 0 and S.cnt3.sum() > 0, "the stream grew no layer 2-4 neuron"
    assert S.l5_conn.sum() > 0 and S.log_n[0] > 0, "no layer-4 neuron learned"
    if config == "learning_stress":
        assert S.complete.sum() > 0 and S.cut.sum() > 0, "no neuron completed"


def test_fast_machine_equals_reference():
    program, layout = build(fixed=derive(DEFAULT), seed=SEED)
    machines = [cls(program.words, layout.rom_words) for cls in (isa.Machine, FastMachine)]
    for m in machines:
        m.run(program.entries["init"])
    for mm, sonar, follow in _frames(30, 2000, seed=3):
        for m in machines:
            for port, v in zip(isa.IN_PORTS, (*mm, sonar, follow)):
                m.ports[port] = v
            m.run(program.entries["tick"])
        ref, fast = machines
        assert list(ref.ram) == [int(v) for v in fast.ram]
        assert ref.out["motor"] == fast.out["motor"]


def test_refuses_turn_epochs_of_their_own():
    p = replace(DEFAULT, learning=replace(DEFAULT.learning, turn_epoch_ms=500))
    with pytest.raises(ValueError, match="turn_epoch_ticks = 500"):
        build(fixed=derive(p))
    with pytest.raises(TypeError, match="FixedParams"):
        build(fixed=DEFAULT)


def test_layout_fits():
    program, layout = build(fixed=derive(DEFAULT), seed=SEED)
    assert layout.ram_used <= isa.RAM_DEPTH and len(layout.rom_words) <= isa.ROM_DEPTH
