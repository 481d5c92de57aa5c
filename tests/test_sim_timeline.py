"""sim.research.timeline: the stretches it draws, from hand-made masks and trajectories (every
expected figure worked out by hand), and the command line."""

import json

import numpy as np
import pytest

from sim.metrics import stays
from sim.research import timeline
from sim.world.arena import ARENA_DIR


def test_intervals_are_the_runs_of_true_in_seconds():
    t = np.arange(10) * 0.5
    mask = np.array([0, 1, 1, 0, 0, 1, 0, 1, 1, 1], bool)
    assert timeline.intervals(mask, t, 0.5) == [(0.5, 1.0), (2.5, 0.5), (3.5, 1.5)]
    assert timeline.intervals(np.zeros(4, bool), t[:4], 0.5) == []


def test_stays_split_a_stop_from_the_driving_around_it():
    t = np.arange(0.0, 30.0, 1.0)
    # 0.08 m/s to 0.8 m (10 s), standing there to 24 s, then 0.08 m/s again
    x = np.where(t < 25, np.minimum(0.08 * t, 0.8), 0.8 + 0.08 * (t - 24))
    # each stretch ends before the first point beyond 0.3 m of its start: from 0 m that is
    # 0.32 m (4 s); from there 0.64 m (8 s); from there, past the stop, 0.96 m (26 s); then the
    # end
    assert stays(t, x, np.zeros_like(t)) == [(0.0, 3.0), (4.0, 7.0), (8.0, 25.0), (26.0, 29.0)]


def _write_run(run, seconds):
    """1 s samples: 2 m from the wall (out of band) for the first 100 s, then 1 m; standing still
    from 300 s on; learning for the first 50 s."""
    run.mkdir(parents=True)
    t = np.arange(seconds)
    x = np.where(t < 300, 0.01 * t, 3.0)
    d = np.where(t < 100, 2.0, 1.0)
    run.joinpath("summary.json").write_text(json.dumps({
        "follow": "right", "period_ms": 1000, "model_seconds": float(seconds),
        "in_band_fraction_last_500s": 1.0}))
    rows = ["time_s,x_m,y_m,heading_deg,d_left_m,d_right_m,learning"] + [
        f"{a:.3f},{b:.4f},1.0000,0.00,2.0000,{e:.4f},{int(a < 50)}" for a, b, e in zip(t, x, d)]
    run.joinpath("trajectory.csv").write_text("\n".join(rows) + "\n")
    run.joinpath("arena.json").write_text((ARENA_DIR / "exp1.json").read_text())


def test_the_command_draws_every_run_of_an_evaluation(tmp_path, capsys):
    for seed in (1, 0):
        for exp in ("exp3", "exp1"):
            _write_run(tmp_path / f"seed{seed}" / f"{exp}-golden", 600)
    names = [f"{r.parent.name}/{r.name}" for r in timeline.runs(tmp_path)]
    assert names == ["seed0/exp1-golden", "seed1/exp1-golden", "seed0/exp3-golden",
                     "seed1/exp3-golden"]
    assert timeline.main([str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "timeline.png")
    assert (tmp_path / "timeline.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_relearnings_are_a_first_epoch_logged_again(tmp_path):
    """JEH learns forward, is interrupted in its turn away's second epoch and resumes it (epoch
    3 follows, no epoch 1), learns the turn toward, and is learned again from 400 s; KEG only
    starts. One relearning, timed at its first epoch's update."""
    rows = [(4, "JEH", "forward", 1), (8, "JEH", "forward", 2), (12, "JEH", "forward", 3),
            (16, "KEG", "forward", 1), (20, "JEH", "left", 1), (24, "JEH", "left", 2),
            (90, "JEH", "left", 3), (94, "JEH", "right", 1), (98, "JEH", "right", 2),
            (102, "JEH", "right", 3), (404, "JEH", "forward", 1), (408, "JEH", "forward", 2),
            (420, "JEH", "left", 1)]
    path = tmp_path / "episodes.csv"
    path.write_text("time_s,cluster,index,situation,movement,epoch\n" + "".join(
        f"{t:.3f},right,{3 if n == 'JEH' else 5},{n},{m},{e}\n" for t, n, m, e in rows))
    assert timeline.relearnings(path) == [(404.0, "JEH")]
    assert timeline.relearnings(tmp_path / "none.csv") == []


def test_a_folder_without_runs_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        timeline.main([str(tmp_path)])
    assert e.value.code == 2
    assert capsys.readouterr().err.strip() == (f"python -m sim.research.timeline: error: "
                                               f"{tmp_path}: no run with a trajectory.csv")
