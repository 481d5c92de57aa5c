"""sim.research.departures: the table of departures from the paper, PROTOCOL=paper, one row restored
alone, the sensor-noise scale reaching the compiled scanner, and the command lines' errors."""

import importlib
import subprocess
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from model.params import DEFAULT
from sim.loop import sensor_rng
from sim.research.departures import DEPARTURES, Setting, noisy_sensors, protocol, restore
from sim.world.arena import load_arena
from sim.world.scan import Scanner

REPO = Path(__file__).resolve().parent.parent


def _changed(a, b, prefix=""):
    """Dotted names of the fields that differ between the parameter objects a and b."""
    out = set()
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "synapses":
            for c, d in zip(x, y):
                out |= {f"synapse.{c.name}.{n}" for n in _changed(c, d)}
        elif hasattr(x, "__dataclass_fields__"):
            out |= _changed(x, y, f"{f.name}.")
        elif x != y:
            out.add(prefix + f.name)
    return out


def test_the_paper_protocol_restores_every_stated_value():
    s = protocol("paper")
    learning = replace(DEFAULT.learning, epoch_ms=1000, turn_near_m=0.9, turn_far_m=1.1,
                       turn_from_start=False, regime_from_start=False,
                       interrupt_on_winner_change=False, start_hold_ms=0, relearn_after_ms=0,
                       forward_stop_m=0.0, away_first=False)
    expected = replace(DEFAULT, receptors=replace(DEFAULT.receptors, isi_at_zero_ms=160.0),
                       activity=replace(DEFAULT.activity, hysteresis=0), learning=learning)
    expected = expected.with_synapse("decision_gate", tau_in_ms=3.0, ase_na=15.83)
    assert s.params == expected
    assert s.front_offset_m == pytest.approx(0.192)          # Sec. III-A: the front of the body
    assert s.limiter is False
    assert s.noise_scale == 1.0
    assert protocol("defaults") == Setting()
    assert Setting().front_offset_m == pytest.approx(0.3)      # the defaults are not touched
    assert DEFAULT.learning.turn_from_start is True


# each row alone changes exactly these (hand-written from the paper's values)
ROWS = {
    "front_offset": (set(), 0.192, True),
    "epoch": ({"learning.epoch_ms"}, 0.3, True),
    "forward_stop": ({"learning.forward_stop_m"}, 0.3, True),
    "turn_reward": ({"learning.turn_from_start"}, 0.3, True),
    "regime_timing": ({"learning.regime_from_start"}, 0.3, True),
    "hysteresis": ({"activity.hysteresis"}, 0.3, True),
    "start_hold": ({"learning.start_hold_ms"}, 0.3, True),
    "relearning": ({"learning.relearn_after_ms"}, 0.3, True),
    "movement_order": ({"learning.away_first"}, 0.3, True),
    "limiter": (set(), 0.3, False),
    "decision_gate": ({"synapse.decision_gate.tau_in_ms", "synapse.decision_gate.ase_na"},
                      0.3, True),
}


@pytest.mark.parametrize("name", sorted(ROWS))
def test_one_row_restored_alone(name):
    changed, front, limiter = ROWS[name]
    s = restore(Setting(), name)
    assert _changed(DEFAULT, s.params) == changed
    assert s.front_offset_m == pytest.approx(front) and s.limiter is limiter
    assert s.restored == (name,)


def test_every_row_is_in_the_table_and_only_motor_persistence_needs_the_model():
    assert {d.name for d in DEPARTURES if d.restorable} == set(ROWS)
    assert [d.name for d in DEPARTURES if not d.restorable] == ["motor_persistence"]
    with pytest.raises(ValueError, match="cannot be restored"):
        restore(Setting(), "motor_persistence")
    with pytest.raises(ValueError, match="unknown departure 'nope'"):
        restore(Setting(), "nope")
    with pytest.raises(ValueError, match="unknown protocol 'papers'"):
        protocol("papers")


class _Stop(Exception):
    pass


def test_make_sim_protocol_paper_reaches_the_controller_and_the_simulator(monkeypatch):
    import sim.__main__ as entry
    seen = {}
    monkeypatch.setattr(entry, "controller_with",
                        lambda backend, *, seed, params: seen.update(params=params) or "ctrl")

    def run(arena, controller, **kw):
        seen.update(controller=controller, **kw)
        raise _Stop
    monkeypatch.setattr(entry, "run_experiment", run)
    with pytest.raises(_Stop):
        entry.main(["--protocol", "paper", "--backend", "golden", "--noise", "3"])
    assert seen["params"] == protocol("paper").params and seen["controller"] == "ctrl"
    assert seen["limiter"] is False
    assert seen["sensors"].laser.front_offset_m == pytest.approx(0.192)
    assert seen["sensors"].laser.range_noise_m == pytest.approx(0.015)
    seen.clear()
    with pytest.raises(_Stop):
        entry.main(["--backend", "golden"])                       # the defaults: by name
    assert seen["controller"] == "golden" and seen["limiter"] is True
    assert seen["sensors"].laser.front_offset_m == pytest.approx(0.3)


def test_make_evaluate_protocol_paper_reaches_the_setting(monkeypatch, tmp_path):
    import sim.research.evaluate as ev
    seen = {}

    def fake(setting, **kw):
        seen.update(setting=setting, **kw)
        raise _Stop
    monkeypatch.setattr(ev, "evaluate_setting", fake)
    with pytest.raises(_Stop):
        ev.main(["--protocol", "paper", "--out", str(tmp_path), "--no-progress"])
    assert seen["setting"] == protocol("paper")
    assert seen["out"] == tmp_path / "protocol=paper"
    with pytest.raises(_Stop):     # one row, then a --set on top, then an explicit front offset
        ev.main(["--restore", "epoch", "--set", "activity.hysteresis=0", "--front-offset", "0.4",
                 "--noise", "0", "--out", str(tmp_path), "--no-progress"])
    s = seen["setting"]
    assert s.params.learning.epoch_ms == 1000 and s.params.activity.hysteresis == 0
    assert (s.front_offset_m, s.noise_scale, s.limiter) == (0.4, 0.0, True)
    assert seen["out"].name == "restore=epoch_activity.hysteresis=0_front0.4_noise0"


def test_the_noise_scale_reaches_the_compiled_scanner():
    walls = load_arena("exp1").walls
    pose = load_arena("exp1").start
    for scale in (1.0, 3.0):
        s = noisy_sensors(noise_scale=scale)
        assert (s.laser.range_noise_m, s.laser.angle_noise_rad, s.sonar.noise_m) == \
            pytest.approx((0.005 * scale, 0.0007 * scale, 0.01 * scale))
    clean = Scanner(noisy_sensors(noise_scale=0), walls, sensor_rng(0)).read(pose)
    again = Scanner(noisy_sensors(noise_scale=0), walls, sensor_rng(1)).read(pose)
    assert np.array_equal(clean.laser, again.laser) and np.array_equal(clean.sonar, again.sonar)
    deviation = {}
    for scale in (1.0, 3.0):
        scanner = Scanner(noisy_sensors(noise_scale=scale), walls, sensor_rng(0))
        deviation[scale] = max(float(np.abs(scanner.read(pose).sonar - clean.sonar).max())
                               for _ in range(50))
    # sonar noise is uniform +-1 cm at 1x: within it, and beyond it at 3x
    assert 0.005 < deviation[1.0] <= 0.01 + 1e-12
    assert 0.01 < deviation[3.0] <= 0.03 + 1e-12
    with pytest.raises(ValueError, match="noise_scale"):
        noisy_sensors(noise_scale=-1)


def _one_line(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("make")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.mark.parametrize("module, args, words", [
    ("sim", ["--protocol", "papr"], ["unknown protocol 'papr'"]),
    ("sim", ["--noise", "-1"], ["--noise", "'-1'"]),
    ("sim", ["--protocol", "paper", "--backend", "oracle"], ["'oracle'"]),
    ("sim.research.evaluate", ["--protocol", "x"], ["unknown protocol 'x'"]),
    ("sim.research.evaluate", ["--restore", "nope"], ["unknown departure 'nope'"]),
    ("sim.research.evaluate", ["--restore", "motor_persistence"], ["cannot be restored"]),
    ("sim.research.evaluate", ["--noise", "inf"], ["'inf'"]),
    ("sim.research.ablate", ["--only", "nope"], ["unknown departure 'nope'"]),
    ("sim.research.ablate", ["--only", "limiter"], ["without the limiter"]),
    ("sim.research.noise_sweep", ["--scales", "1,-3"], ["'1,-3'"]),
    ("sim.research.search", ["--trials", "1", "--seeds", "4,5"], ["tuning seeds", "'4,5'"]),
    ("sim.research.search", ["--trials", "0"], ["'0'"]),
    ("sim.research.search", ["--trials", "1", "--turn-rate", "-0.1"], ["--turn-rate", "-0.1"]),
    ("sim.research.search", ["--trials", "1", "--forward-speed", "nan"], ["'nan'"]),
])
def test_bad_inputs_are_one_line_and_exit_2(module, args, words, capsys):
    main = importlib.import_module("sim.__main__" if module == "sim" else module).main
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(args)
    out, err = capsys.readouterr()
    line = _one_line(subprocess.CompletedProcess(args, exc.value.code, out, err))
    for w in words:
        assert w in line, (w, line)


def test_make_refuses_a_bad_protocol():
    proc = subprocess.run(["make", "-s", "--no-print-directory", "evaluate", "PROTOCOL=papr"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert "unknown protocol 'papr'" in _one_line(proc)


def test_a_long_evaluation_label_is_cut_with_a_digest():
    from sim.research.evaluate import MAX_LABEL, label
    sets = tuple(f"learning.epoch_ms={1000 + i}" for i in range(12))
    a = label(Setting(), sets=sets)
    b = label(Setting(), sets=sets[:-1] + ("learning.epoch_ms=9999",))
    assert len(a) == MAX_LABEL and a != b and a.startswith("learning.epoch_ms=1000_")
    assert label(Setting(), sets=sets[:2]) == "learning.epoch_ms=1000_learning.epoch_ms=1001"
