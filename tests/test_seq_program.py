"""The sequencer's controller program (`hdl.seq.program`) against the golden model, tick by tick.

The program runs on the instruction set's reference interpreter (`isa.Machine`, which also
checks the timing contract on every slot) for a short stream and on its compiled twin
(`hdl.seq.fast.FastMachine`) for long ones, in the four configurations of the lane
controller's regressions (`cocotb_tests.stimulus.CONFIGS`) and on their frame streams.
Every golden state array the layout holds is compared (`Layout.state`), with the motor command
of every tick. Streams with vetoed ticks (the frame's ``vetoed``: `model.blocks.learning`) hold
the unscored end of a learning movement to the golden model's too."""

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
from model.state import EP_MOVEMENT, EP_RUNNING, EP_TICK

STREAM_TICKS = {"default": 20000, "learning_stress": 15000, "variants": 25000,
                "variants_boundary": 10000}
COMPARE_EVERY = 10
# 200-ms epochs and a 100-ms hold (as tests/test_vetoed.py), so that many episodes run
FAST = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100))


def _frames(n_ticks: int, d_max: int, seed: int = 1):
    """One (mm, sonar, follow) per tick from the lane controller's random stream."""
    out = []
    for step, mm, sonar, follow in random_frames(random.Random(seed), d_max):
        out.extend([(mm, sonar, follow)] * step)
        if len(out) >= n_ticks:
            return out[:n_ticks]


def _golden_frame(mm, sonar, follow, vetoed: bool) -> SensorFrame:
    return SensorFrame(*(d / 1000.0 for d in mm), sonar, follow, vetoed=vetoed)


def _vetoes(fixed, every: int, seed: int = 2):
    """A host's vetoes, from the episode state ``ep`` and the tick's d_front (mm): about one
    tick in ``every``, and one in two of those on which the running epoch would end scored (its
    last tick, or a forward's stop), where the veto takes precedence."""
    rng = random.Random(seed)

    def veto(ep, d_front: int) -> bool:
        stop = ep[EP_MOVEMENT] == 0 and 0 < fixed.forward_stop_mm >= d_front
        ends = ep[EP_RUNNING] and (ep[EP_TICK] + 1 == fixed.epoch_ticks or stop)
        return rng.random() < (1 / 2 if ends else 1 / every)
    return veto


def _compare(layout, machine, g: GoldenController) -> list[str]:
    """Where the machine's state arrays and the golden model's differ (`Layout.diff`)."""
    return [str(d) for d in layout.diff(machine.ram[:layout.ram_used], g.state, g.hold)]


def _run(machine_cls, params, n_ticks: int, every: int, vetoes: int = 0):
    """The program and the golden model on one stream, vetoed as `_vetoes` (``vetoes``: its
    ``every``; 0: never); the state compared every ``every`` ticks and after each vetoed tick.
    Returns the golden model and the vetoed ticks that found an episode running."""
    program, layout = build(fixed=derive(params), seed=SEED)
    m = machine_cls(program.words, layout.rom_words)
    assert m.run(program.entries["init"]) == program.slots["init"]
    g = GoldenController(params=params, seed=SEED)
    assert _compare(layout, m, g) == []
    veto = _vetoes(g.fixed, vetoes) if vetoes else None
    vetoed_running = []
    for t, (mm, sonar, follow) in enumerate(_frames(n_ticks, g.fixed.d_max_mm)):
        ep = g.state.ep.copy()
        vetoed = veto is not None and veto(ep, min(mm[1], g.fixed.d_max_mm))
        if vetoed and ep[EP_RUNNING]:
            vetoed_running.append(ep)
        for port, v in zip(isa.IN_PORTS, (*mm, sonar, follow, vetoed)):
            m.ports[port] = v
        move = int(g.tick(_golden_frame(mm, sonar, follow, vetoed)))
        assert m.run(program.entries["tick"]) == program.slots["tick"]
        assert m.out["motor"] == move, f"tick {t}: motor {m.out['motor']}, golden {move}"
        if t % every == 0 or t == n_ticks - 1 or vetoed:
            assert _compare(layout, m, g) == [], f"tick {t}"
    return g, vetoed_running


def test_reference_interpreter_equals_golden():
    """isa.Machine: the timing contract holds on every slot, the state equals every tick."""
    _run(isa.Machine, DEFAULT, 40, 1)


@pytest.mark.parametrize("config", sorted(STREAM_TICKS))
def test_program_equals_golden(config):
    g, _ = _run(FastMachine, CONFIGS[config], STREAM_TICKS[config], COMPARE_EVERY)
    S = g.state
    assert S.cnt2.sum() > 0 and S.cnt3.sum() > 0, "the stream grew no layer 2-4 neuron"
    assert S.l5_conn.sum() > 0 and S.log_n[0] > 0, "no layer-4 neuron learned"
    if config == "learning_stress":
        assert S.complete.sum() > 0 and S.cut.sum() > 0, "no neuron completed"


@pytest.mark.parametrize("params, n_ticks", [(FAST, 30000), (CONFIGS["variants_boundary"], 40000)],
                         ids=["fast", "variants_boundary"])
def test_vetoed_ticks_equal_golden(params, n_ticks):
    """Vetoed ticks in the random stream (`_vetoes`, about one in 200): some find a learning
    movement running, forwards and turns, some of them on the tick its epoch would have ended
    scored, so that the unscored end is compared with the golden model's; other epochs end
    scored."""
    g, vetoed_running = _run(FastMachine, params, n_ticks, COMPARE_EVERY, vetoes=200)
    moves = {int(ep[EP_MOVEMENT]) for ep in vetoed_running}
    at_end = sum(int(ep[EP_TICK]) + 1 == g.fixed.epoch_ticks for ep in vetoed_running)
    assert len(vetoed_running) >= 10 and moves == {0, 1, 2} and at_end >= 2
    assert g.state.log_n[0] > 0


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


def test_fast_machine_equals_reference_on_vetoed_ticks():
    """From the same RAM and registers, on the first vetoed ticks of the 200-ms stream that
    find an episode running (the reference interpreter is too slow to reach them itself)."""
    program, layout = build(fixed=derive(FAST), seed=SEED)
    fast = FastMachine(program.words, layout.rom_words)
    fast.run(program.entries["init"])
    ep = layout.ram["ep"]
    veto = _vetoes(derive(FAST), 200)
    checked = 0
    for mm, sonar, follow in _frames(30000, 2000):
        vetoed = veto(fast.ram[ep.base:ep.base + ep.depth], min(mm[1], 2000))
        for port, v in zip(isa.IN_PORTS, (*mm, sonar, follow, vetoed)):
            fast.ports[port] = v
        if not (vetoed and fast.ram[ep.base + EP_RUNNING]):
            fast.run(program.entries["tick"])
            continue
        ref = isa.Machine(program.words, layout.rom_words)
        ref.regs, ref.ram = [int(v) for v in fast.regs], [int(v) for v in fast.ram]
        ref.ports.update(zip(isa.IN_PORTS, (*mm, sonar, follow, vetoed)))
        for m in (ref, fast):
            m.run(program.entries["tick"])
        assert ref.ram == [int(v) for v in fast.ram] and ref.out["motor"] == fast.out["motor"]
        checked += 1
        if checked == 4:
            return
    raise AssertionError(f"only {checked} vetoed ticks found an episode running")


def test_refuses_turn_epochs_of_their_own():
    p = replace(DEFAULT, learning=replace(DEFAULT.learning, turn_epoch_ms=500))
    with pytest.raises(ValueError, match="turn_epoch_ticks = 500"):
        build(fixed=derive(p))
    with pytest.raises(TypeError, match="FixedParams"):
        build(fixed=DEFAULT)


def test_layout_fits():
    program, layout = build(fixed=derive(DEFAULT), seed=SEED)
    assert layout.ram_used <= isa.RAM_DEPTH and len(layout.rom_words) <= isa.ROM_DEPTH
