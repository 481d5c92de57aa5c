"""sim.research.wall_end: the passes round the middle wall's end, from hand-made trajectories (every
expected figure below is worked out by hand from the inputs)."""

import json

import numpy as np
import pytest

from sim.research import wall_end
from sim.world.arena import ARENA_DIR, load_arena

PERIOD_S = 0.01


def test_the_end_is_the_middle_walls_end_face_in_both_rooms():
    for name in ("exp1", "exp2"):
        seg = load_arena(name).walls.segments
        assert [5.95, 3.0, 6.05, 3.0] in seg.tolist()          # its 0.1-m end face
    assert wall_end.END_M == (6.0, 3.0)


def _trajectory(seconds, stays, readings):
    """Samples every PERIOD_S: far from the end but during ``stays`` ((from, to) s, 1 m north
    of it), 1.0 m from the wall but for ``readings`` ((from, to, d) s, m)."""
    t = np.arange(round(seconds / PERIOD_S)) * PERIOD_S
    x, y, d = np.zeros_like(t), np.zeros_like(t), np.ones_like(t)
    for a, b in stays:
        x[(t >= a) & (t < b)], y[(t >= a) & (t < b)] = 6.0, 4.0
    for a, b, v in readings:
        d[(t >= a) & (t < b)] = v
    return t, x, y, d


def test_a_pass_is_a_stay_at_the_end_of_20_s_or_more_and_counts_its_time_out_of_band():
    t, x, y, d = _trajectory(200.0, [(50.0, 100.0), (150.0, 160.0)],
                             [(60.0, 70.0, 2.0), (120.0, 125.0, 1.3), (152.0, 154.0, 0.7)])
    all_round = np.where((t >= 60.0) & (t < 66.0), 1.0, d)   # 6 s of the 10 seen all round
    found = wall_end.passes(t, x, y, d, all_round, period_s=PERIOD_S)
    assert len(found) == 1                 # the 10-s stay is a graze
    assert found[0].start_s == pytest.approx(50.0) and found[0].end_s == pytest.approx(99.99)
    assert found[0].out_of_band_s == pytest.approx(10.0)    # not the 5 s away from the end
    assert found[0].out_of_band_all_round_s == pytest.approx(4.0)
    # south of the end by more than 0.5 m (beside the middle wall) is not at the end
    assert not wall_end.at_the_end(np.array([6.0]), np.array([2.4]))[0]
    assert wall_end.at_the_end(np.array([6.0]), np.array([2.6]))[0]


def _write_run(run, seconds, stays, readings):
    run.mkdir(parents=True)
    t, x, y, d = _trajectory(seconds, stays, readings)
    in_band = ((d >= 0.8) & (d <= 1.2))[t >= seconds - 500]
    run.joinpath("summary.json").write_text(json.dumps({
        "follow": "right", "period_ms": 10, "model_seconds": seconds,
        "in_band_fraction_last_500s": float(np.mean(in_band))}))
    rows = ["time_s,x_m,y_m,heading_deg,d_left_m,d_right_m"] + [
        f"{a:.3f},{b:.4f},{c:.4f},0.00,2.0000,{e:.4f}" for a, b, c, e in zip(t, x, y, d)]
    run.joinpath("trajectory.csv").write_text("\n".join(rows) + "\n")
    run.joinpath("arena.json").write_text((ARENA_DIR / "exp1.json").read_text())


def test_the_report_separates_the_time_lost_at_the_end(tmp_path, capsys):
    # the last 500 s (100-600 s): 10 + 5 s out at the end (3 %), 20 s elsewhere (4 %): 93 % in
    # band, 96 % without the end's share. At the end the robot stands 1 m north of it heading
    # east, so all round it is 1.0 m from the end face: in band
    _write_run(tmp_path / "seed0" / "exp1-golden", 600.0, [(150.0, 250.0), (520.0, 560.0)],
               [(150.0, 160.0, 2.0), (300.0, 320.0, 1.3), (520.0, 525.0, 2.0)])
    found, lost_there, _ = wall_end.run_passes(tmp_path / "seed0" / "exp1-golden")
    assert [q.out_of_band_s for q in found] == pytest.approx([10.0, 5.0])
    assert [q.out_of_band_all_round_s for q in found] == [0.0, 0.0]
    assert lost_there == pytest.approx(0.03)
    assert wall_end.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "seed0/exp1-golden: in band 93.0% of the last 500 s, 3.0% out of it at the end" in out
    assert ("1 pass after 500 s: a median of 5.0 s out of band each (5.0-5.0 s), all round "
            "0.0 s (0.0-0.0 s)") in out
    assert "150-250: 10.0 s (0.0 s all round)" in out
    assert ("1 of 1 runs are out of band at the end in their last 500 s; 0 reach 95%, 1 would "
            "with no time out of band there") in out


def test_a_folder_without_runs_or_a_broken_run_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        wall_end.main([str(tmp_path)])
    assert e.value.code == 2
    assert capsys.readouterr().err.strip() == (f"python -m sim.research.wall_end: error: "
                                               f"{tmp_path}: no exp1 or exp2 run with a "
                                               "trajectory.csv")
    run = tmp_path / "seed0" / "exp2-golden"
    run.mkdir(parents=True)
    run.joinpath("trajectory.csv").write_text("time_s,x_m,y_m\n0.0,1.0,1.0\n")
    run.joinpath("summary.json").write_text("{}")
    with pytest.raises(SystemExit) as e:
        wall_end.main([str(tmp_path)])
    assert e.value.code == 2
    assert "exp2-golden: not a readable run (KeyError: 'follow')" in capsys.readouterr().err


def test_a_loss_of_the_wall_is_split_at_the_first_turn_toward_it():
    # the wall lost at 10-15 s (turned toward from 12 s), 20-22 s (never turned toward) and from
    # 30 s to the end (not over: left out); in band meanwhile, and turning toward at 16-17 s
    t = np.arange(4000) * PERIOD_S
    d = np.where(((t >= 10) & (t < 15)) | ((t >= 20) & (t < 22)) | (t >= 30), 2.0, 1.0)
    toward = ((t >= 12) & (t < 14)) | ((t >= 16) & (t < 17))
    found = wall_end.losses(t, d, toward)
    assert [(q.start_s, q.end_s) for q in found] == [pytest.approx((10.0, 15.0)),
                                                     pytest.approx((20.0, 22.0))]
    assert found[0].to_turn_s == pytest.approx(2.0)
    assert found[1].to_turn_s is None
    # 1.99 m is a wall seen, not lost
    assert wall_end.losses(t[:3], np.array([1.99, 2.0, 1.0]), np.zeros(3, bool))[0].start_s \
        == pytest.approx(PERIOD_S)


def test_the_report_gives_the_losses_of_the_passes_with_the_wheels_movement(tmp_path, capsys):
    run = tmp_path / "seed0" / "exp1-golden"
    _write_run(run, 600.0, [(520.0, 560.0)], [(520.0, 524.0, 2.0), (530.0, 536.0, 2.0)])
    # the same run with the wheels' movement: forward, turning right (toward the wall followed
    # on the right) from 521 s and from 535 s: 1 s and 5 s after each loss began
    lines = run.joinpath("trajectory.csv").read_text().splitlines()
    rows = [lines[0] + ",driven"]
    for row in lines[1:]:
        t = float(row.split(",")[0])
        rows.append(row + "," + ("forward+right" if 521 <= t < 523 or 535 <= t < 536
                                 else "forward"))
    run.joinpath("trajectory.csv").write_text("\n".join(rows) + "\n")
    (q,), _, _ = wall_end.run_passes(run)
    assert [(x.start_s, x.end_s, x.to_turn_s) for x in q.losses] == [
        pytest.approx((520.0, 524.0, 1.0)), pytest.approx((530.0, 536.0, 5.0))]
    assert wall_end.main([str(tmp_path)]) == 0
    assert ("the wall lost 2 times a pass (median, 2-2), 5.0 s each (median); the wheels turn "
            "toward the wall 3.0 s after it is lost and it is seen again 2.0 s later (medians of "
            "the 2 of 2 losses that turn)") in capsys.readouterr().out
