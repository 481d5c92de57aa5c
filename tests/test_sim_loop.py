"""The closed loop with test-only scripted controllers: determinism, collisions, outputs, CLI."""

import csv
import re
import json

import numpy as np
import pytest

import sim.__main__
import sim.loop
from model.frame import Move, Side
from sim.__main__ import main
from sim.world import pioneer
from sim.world.limiter import CLEARANCE_M, HORIZON_S
from sim.loop import run_experiment
from sim.metrics import in_band, in_band_fraction, longest_stay, out_of_band_fractions
from sim.world.sonar import SONAR_NOISE_M
from sim.output.files import write_run
from sim.world.robot import FORWARD_SPEED_M_S

STATS = {"layer_counts": {"l2_left": 0}, "learned": []}


class Forward:
    """Test-only: always forward; records what the loop hands it."""

    def __init__(self):
        self.requests, self.frames = [], 0

    def run(self, frame, n_ticks):
        self.requests.append(n_ticks)
        self.frames += 1
        return Move.FORWARD

    def stats(self):
        return STATS


class BangBang:
    """Test-only wall follower: turn away when the front is near, else steer into the band."""

    def run(self, frame, n_ticks):
        toward, away = ((Move.RIGHT, Move.LEFT) if frame.follow == Side.RIGHT
                        else (Move.LEFT, Move.RIGHT))
        if frame.d_front < 0.9:
            return away
        if frame.d_side < 0.9:
            return Move.FORWARD | away
        if frame.d_side > 1.1:
            return Move.FORWARD | toward
        return Move.FORWARD

    def stats(self):
        return STATS


def test_longest_stay_finds_a_robot_turning_in_place():
    t = np.arange(0.0, 400.0, 0.01)
    # drives at 0.05 m/s for 100 s, stands (turning in place) for 200 s, drives on
    x = np.concatenate([0.05 * t[t < 100], np.full(np.sum((t >= 100) & (t < 300)), 5.0),
                        5.0 + 0.05 * (t[t >= 300] - 300)])
    y = np.zeros_like(t)
    # a stretch begins at the first point beyond 0.3 m of the last one's start: every 0.3005 m
    # (6.01 s); the 17th begins at 4.808 m (96.16 s), holds the stop, and its last point within
    # 0.3 m is at 5.108 m (302.15 s)
    assert longest_stay(t, x, y) == pytest.approx(302.15 - 96.16, abs=0.015)
    assert longest_stay(t[t < 100], x[t < 100], y[t < 100]) == pytest.approx(6.0, abs=0.02)
    assert longest_stay(t[:1], x[:1], y[:1]) == 0.0


def test_loop_ticks_and_trajectory_shape():
    ctl = Forward()
    r = run_experiment("exp1", ctl, duration_s=2.0, seed=0, period_ms=5)
    assert r.steps == 400 and ctl.frames == 400 and set(ctl.requests) == {5}
    assert r.model_seconds == 2.0
    np.testing.assert_allclose(r.time_s[:3], [0.0, 0.005, 0.01])
    # exp1 starts at (2.5, 1.0) heading east; the pose of step k is the one before it moved
    assert (r.x[0], r.y[0]) == (2.5, 1.0)
    assert r.x[-1] == pytest.approx(2.5 + FORWARD_SPEED_M_S * (2.0 - 0.005))
    assert set(r.timing_s) == {"sensing", "controller", "limiter", "physics", "other"}


def test_same_seed_same_run_other_seed_other_noise():
    a = run_experiment("exp3", BangBang(), duration_s=20.0, seed=7)
    b = run_experiment("exp3", BangBang(), duration_s=20.0, seed=7)
    c = run_experiment("exp3", BangBang(), duration_s=20.0, seed=8)
    for name in ("x", "y", "heading_rad", "move", "d_left", "d_front", "d_right", "closest_sonar"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.d_right, c.d_right)


def test_driving_straight_into_a_wall_collides_without_the_limiter():
    # exp1: the middle wall stands 3.45 m ahead of the start; 25 s at 0.2 m/s reach it
    r = run_experiment("exp1", Forward(), duration_s=25.0, seed=0, forward_speed=0.2,
                       limiter=False)
    assert r.collisions == 1
    assert r.min_clearance_m < 0.005
    assert r.summary()["collisions"] == 1
    assert r.summary()["limiter"] == {"on": False, "vetoed_steps": 0, "vetoed_steps_last_500s": 0}
    np.testing.assert_array_equal(r.driven, r.move)


def test_the_limiter_stops_the_robot_short_of_the_wall():
    r = run_experiment("exp1", Forward(), duration_s=25.0, seed=0, forward_speed=0.2)
    s = r.summary()
    assert s["collisions"] == 0 and s["limiter"]["on"]
    # it stops where 1 s more (the horizon) would bring it within the clearance of the wall,
    # to within the sonars' +-10 mm noise
    stop = CLEARANCE_M + 0.2 * HORIZON_S
    assert stop - 0.002 < s["min_clearance_m"] < stop + SONAR_NOISE_M + 0.001
    assert (r.move == Move.FORWARD).all()
    vetoed = r.driven != r.move
    assert (r.driven[vetoed] == Move.NONE).all()
    # from the first veto on it stands but for the odd step the noise lets through
    first = int(np.argmax(vetoed))
    assert 0 < first and vetoed[first:].mean() > 0.99
    assert s["limiter"]["vetoed_steps"] == np.count_nonzero(vetoed)


def test_closed_loop_wall_following_stays_in_band():
    r = run_experiment("exp1", BangBang(), duration_s=120.0, seed=0, forward_speed=0.2,
                       turn_rate=0.3)
    s = r.summary()
    assert s["collisions"] == 0 and s["min_clearance_m"] > 0.3
    assert s["in_band_fraction"] > 0.8
    assert s["path_length_m"] > 15.0
    assert set(s["move_fractions"]) <= {"forward", "left", "right", "forward+left", "forward+right"}
    np.testing.assert_array_equal(r.d_follow, r.d_right)
    # all round the sector is the side region's and more, without noise: never farther than
    # the sensed distance but for the 5-mm range noise; round the middle wall's end, the steps
    # where the side region lost the wall were all inside the band all round
    all_round = r.d_follow_all_round
    assert np.all(all_round <= r.d_follow + pioneer.LASER_RANGE_NOISE_M + 1e-6)
    lost = r.d_follow >= 2.0
    assert lost.any() and np.all(in_band(all_round[lost]))
    assert s["in_band_fraction_last_500s_all_round"] == pytest.approx(in_band_fraction(all_round))
    assert s["in_band_fraction_last_500s_all_round"] > s["in_band_fraction_last_500s"]


def test_out_of_band_splits_near_far_and_the_wall_lost():
    d = np.array([0.5, 0.79, 0.8, 1.0, 1.2, 1.21, 1.99, 2.0, 2.0, 2.0])
    assert out_of_band_fractions(d) == {"near": 0.2, "far": 0.2, "lost": 0.3}
    assert in_band_fraction(d) == pytest.approx(0.3)     # the four shares cover every sample
    assert all(np.isnan(v) for v in out_of_band_fractions(np.array([])).values())
    assert out_of_band_fractions(d, band=(0.4, 1.995)) == {"near": 0.0, "far": 0.0, "lost": 0.3}


def test_run_files(tmp_path):
    r = run_experiment("exp2", BangBang(), duration_s=10.0, seed=3)
    run_dir = write_run(r, tmp_path)
    assert run_dir == tmp_path / "exp2-BangBang"
    summary = json.loads((run_dir / "summary.json").read_text())
    for key in ("arena", "backend", "seed", "model_seconds", "wall_seconds", "in_band_fraction",
                "in_band_fraction_last_500s", "out_of_band_last_500s",
                "in_band_fraction_last_500s_all_round", "collisions",
                "min_clearance_m", "layer_counts", "learned"):
        assert key in summary
    assert summary["arena"] == "exp2" and summary["follow"] == "left" and summary["seed"] == 3
    with (run_dir / "trajectory.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == r.steps
    assert rows[0]["move"] in {"forward", "forward+left", "forward+right", "left", "right"}
    assert rows[0]["driven"] == rows[0]["move"]     # nothing within the limiter's reach
    assert summary["limiter"]["on"] and summary["limiter"]["vetoed_steps"] == 0
    assert float(rows[0]["heading_deg"]) == -180.0      # exp2 starts heading west
    assert (run_dir / "proximity.png").stat().st_size > 0 and (run_dir / "path.png").exists()
    assert (run_dir / "learned_ase.png").exists()


def test_cli_writes_the_run_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sim.loop, "controller_for", lambda backend, seed: BangBang())
    monkeypatch.setattr(sim.__main__, "BACKENDS", sim.loop.BACKENDS + ("scripted",))
    assert main(["--arena", "exp3", "--backend", "scripted", "--duration", "5", "--seed", "1",
                 "--out", str(tmp_path), "--no-progress"]) == 0
    summary = json.loads((tmp_path / "exp3-scripted" / "summary.json").read_text())
    assert summary["backend"] == "scripted" and summary["model_seconds"] == 5.0
    assert "exp3-scripted" in capsys.readouterr().out


@pytest.mark.parametrize("kwargs, message", [
    ({"period_ms": 0}, "period_ms must be a positive whole number"),
    ({"period_ms": 2.5}, "not 2.5"),
    ({"duration_s": -1}, "duration_s must be a positive number of seconds, not -1"),
    ({"duration_s": 0.001}, "shorter than one period"),
    ({"seed": -3}, "seed must be a non-negative integer, not -3"),
])
def test_run_parameters_are_checked(kwargs, message):
    args = {"duration_s": 1.0, "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=message):
        run_experiment("exp1", Forward(), **args)


def test_stats_must_carry_layer_counts_and_learned():
    class NoStats(Forward):
        def stats(self):
            return {"layer_counts": {}}

    with pytest.raises(ValueError, match=r"lacks \['learned'\]"):
        run_experiment("exp1", NoStats(), duration_s=0.1, seed=0)


def _check_episodes(r, run_dir, start_tick):
    with (write_run(r, run_dir) / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    own = [e for e in r.stats["ase_log"] if e["tick"] >= start_tick]
    assert len(rows) == len(own) > 3
    assert [float(e["time_s"]) for e in rows] == [(e["tick"] - start_tick) / 1000 for e in own]
    forward = [e for e in rows if e["movement"] == "forward"]
    assert forward
    for e in rows:
        assert re.fullmatch(r"[IJK][DE][A-CF-H]", e["situation"]), e
        assert 1 <= int(e["epoch"]) <= 3 and 0.0 <= float(e["reward"]) <= 1.0
    for e in forward:
        d = float(e["d_front_m"])
        expected = 1.0 if d >= 0.9 else 0.1 + d
        assert abs(float(e["reward"]) - expected) < 2e-3, e


def test_episodes_log_matches_the_sensed_rewards(tmp_path):
    """episodes.csv: one row per TD update, each forward reward equal to (12) of the front
    distance the simulator sensed at that tick (r = 1 at >= 0.9 m, else 0.1 + d_front); a run
    that continues a network (as exp2 continues exp1's) lists its own updates only, timed from
    its own start."""
    from model.controller import make_controller
    ctrl = make_controller("golden", seed=0)
    first = run_experiment("exp1", ctrl, duration_s=40.0, seed=0)
    assert first.start_tick == 0
    _check_episodes(first, tmp_path / "first", 0)
    second = run_experiment("exp2", ctrl, duration_s=40.0, seed=0)
    assert second.start_tick == 40_000
    _check_episodes(second, tmp_path / "second", 40_000)
