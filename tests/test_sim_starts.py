"""sim.research.starts: learning movements' starts and how long their winner held, from hand-made
trajectories (every expected figure is worked out by hand from the inputs)."""

import numpy as np
import pytest

from sim.research import starts

PERIOD_S = 0.01


def _steps(n, winners, learning):
    """n steps; ``winners`` and ``learning`` as (from step, to step, value) runs over a winner of
    -1 and no learning."""
    active, running = np.full(n, -1), np.zeros(n, int)
    for a, b, v in winners:
        active[a:b] = v
    for a, b in learning:
        running[a:b] = 1
    return np.arange(n) * PERIOD_S, active, running


def test_each_start_with_the_time_its_winner_held():
    # neuron 4 wins at step 100 for 20 steps (0.2 s), 14 from 120 to the end; a movement starts
    # at step 105 and runs to 600; neuron 14's own movement starts at step 700, held to the end
    t, active, running = _steps(1000, [(100, 120, 4), (120, 1000, 14)], [(105, 600), (700, 800)])
    found = starts.starts(t, active, running)
    assert [(s.winner, round(s.time_s, 2)) for s in found] == [(4, 1.05), (14, 7.0)]
    assert found[0].held_s == pytest.approx(0.15)     # steps 105-119
    assert found[1].held_s == pytest.approx(3.0)      # steps 700-999, to the run's end


def test_a_movement_running_from_the_first_step_is_not_a_start():
    t, active, running = _steps(50, [(0, 50, 2)], [(0, 50)])
    assert starts.starts(t, active, running) == []


def _write(run, active, running):
    run.mkdir(parents=True)
    rows = ["time_s,x_m,y_m,heading_deg,move,driven,d_left_m,d_front_m,d_right_m,closest_sonar,"
            "l4_active,learning"]
    rows += [f"{i * PERIOD_S:.3f},0,0,0,forward,forward,2,2,1,7,{a},{r}"
             for i, (a, r) in enumerate(zip(active, running))]
    run.joinpath("trajectory.csv").write_text("\n".join(rows) + "\n")


def test_main_reports_per_experiment(tmp_path, capsys):
    _, active, running = _steps(400, [(0, 10, 1), (10, 400, 3)], [(6, 50), (240, 300)])
    _write(tmp_path / "seed0" / "exp1-golden", active, running)
    assert starts.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    # starts at step 6 (neuron 1 holds 4 steps: 0.04 s) and 240 (neuron 3 to the end: 1.6 s)
    assert "exp1: 2 starts; the winner held a median of 0.82 s after, less than 0.5 s at 50%" in out


def test_main_refuses_a_run_without_the_columns(tmp_path, capsys):
    run = tmp_path / "seed0" / "exp1-board"
    run.mkdir(parents=True)
    run.joinpath("trajectory.csv").write_text("time_s,x_m\n0.000,0\n")
    with pytest.raises(SystemExit) as e:
        starts.main([str(tmp_path)])
    assert e.value.code == 2
    assert "no l4_active and learning columns" in capsys.readouterr().err
