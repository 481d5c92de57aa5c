"""The safety limiter (sim/world/limiter.py): which part of a movement it lets through, at poses
whose geometry is worked out by hand from the body's outline (sim/world/pioneer.py)."""

import math

import numpy as np
import pytest

from model.frame import Move
from sim.world import pioneer
from sim.world.geometry import Walls
from sim.world.limiter import Limiter
from sim.world.sensors import Sensors

F, L, R = Move.FORWARD, Move.LEFT, Move.RIGHT
MOVES = (F, L, R, F | L, F | R)


def _allowed(walls, *, pose=(0.0, 0.0, 0.0), **kwargs):
    reading = Sensors().read(Walls(walls), pose, np.random.default_rng(0))
    lim = Limiter(forward_speed=0.1, turn_rate=0.15, **kwargs)
    return {m: lim.apply(m, reading.laser, reading.sonar) for m in MOVES}


def test_open_space_lets_every_movement_through():
    assert _allowed([(-3, 1.0, 3, 1.0), (-3, -1.0, 3, -1.0)]) == {m: m for m in MOVES}
    assert _allowed([(-3, 1.0, 3, 1.0)])[Move.NONE | F] == F


def test_a_wall_ahead_stops_the_forward_part_only():
    # the front of the body at 0.210 m: a wall at 0.30 m is 0.09 m away, and 1 s at 0.1 m/s
    # would touch it; turning in place keeps the front corners (0.299 m from the axle) clear
    got = _allowed([(0.30, -3, 0.30, 3)])
    assert got == {F: Move.NONE, L: L, R: R, F | L: L, F | R: R}
    # 0.5 m ahead: 0.29 m away, 0.19 m after 1 s: everything goes
    assert _allowed([(0.5, -3, 0.5, 3)]) == {m: m for m in MOVES}


def test_a_wall_close_alongside_blocks_both_turns_not_forward():
    # a wall 0.24 m to the left, 0.0275 m from the body's side: 8.6 degrees of turn either way
    # swing a corner into it (front corner 0.299 m, rear corner 0.368 m from the axle), forward
    # keeps the gap, so the robot can leave along the wall
    got = _allowed([(-3, 0.24, 3, 0.24)])
    assert got == {F: F, L: Move.NONE, R: Move.NONE, F | L: F, F | R: F}


def test_a_longer_horizon_stops_the_turns_sooner():
    # 0.30 m to the left, 0.0875 m from the side: turning left in place, the front-left corner
    # (0.299 m from the axle) is still 0.058 m from it after the 8.6 degrees of the default 1 s,
    # 0.006 m after the 34 degrees of 4 s; turning right, the rear-left corner meets it after
    # 19 degrees: over 4 s both turns are stopped
    walls = [(-3, 0.30, 3, 0.30)]
    got = _allowed(walls)
    assert got[F] == F and got[L] == L
    longer = _allowed(walls, horizon_s=4.0)
    assert longer[L] == longer[R] == Move.NONE


def test_a_larger_clearance_vetoes_earlier():
    walls = [(0.5, -3, 0.5, 3)]
    assert _allowed(walls)[F] == F
    assert _allowed(walls, clearance_m=0.2)[F] == Move.NONE      # 0.19 m left after 1 s


def test_the_limiter_reads_the_robot_frame():
    # the same wall ahead, the robot at another pose, turned 90 degrees: the same decisions
    x, y, th = 2.0, -1.0, math.pi / 2
    assert _allowed([(x - 3, y + 0.30, x + 3, y + 0.30)], pose=(x, y, th))[F] == Move.NONE
    assert _allowed([(x + 0.30, y - 3, x + 0.30, y + 3)], pose=(x, y, th))[F] == F


def test_gap_is_the_distance_to_the_body_outline():
    lim = Limiter(forward_speed=0.1, turn_rate=0.15)
    front, half = pioneer.BODY_FRONT_M, pioneer.BODY_WIDTH_M / 2
    assert lim.gap(np.array([[front + 0.3, 0.0]])) == pytest.approx(0.3)
    assert lim.gap(np.array([[0.0, -half - 0.1], [front + 0.3, 0.0]])) == pytest.approx(0.1)
    assert lim.gap(np.array([[front + 0.3, half + 0.4]])) == pytest.approx(0.5)
    assert lim.gap(np.array([[0.0, 0.0]])) == 0.0


@pytest.mark.parametrize("kwargs, message", [
    ({"clearance_m": -0.1}, "clearance_m must be a positive finite number, not -0.1"),
    ({"horizon_s": float("nan")}, "horizon_s must be a positive finite number, not nan"),
    ({"forward_speed": 0}, "forward_speed must be a positive finite number, not 0"),
    ({"turn_rate": True}, "turn_rate must be a positive finite number, not True"),
])
def test_parameters_are_checked(kwargs, message):
    args = {"forward_speed": 0.1, "turn_rate": 0.15, **kwargs}
    with pytest.raises(ValueError, match=message):
        Limiter(**args)


def test_run_experiment_refuses_a_limiter_of_another_kind():
    from sim.loop import run_experiment
    with pytest.raises(TypeError, match="limiter must be True, False or a "
                                        "sim.world.limiter.Limiter, not 'yes'"):
        run_experiment("exp1", None, duration_s=1.0, seed=0, limiter="yes")
