"""Drive kinematics and collisions of the dynamic pymunk body."""

import math

import pytest

from model.frame import Move
from sim.world import pioneer
from sim.world.arena import parse_arena
from sim.world.physics import World

ROOM = {"walls": [[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]],
        "start": {"x": 5.0, "y": 5.0, "heading_deg": 0.0}, "follow": "right"}


def _world(**kw) -> World:
    # the kinematics at 0.2 m/s and 0.3 rad/s (not the defaults), unless a test says otherwise
    speeds = {"forward_speed": 0.2, "turn_rate": 0.3, **kw}
    return World(parse_arena(ROOM, name="room", where="test"), **speeds)


def _drive(world: World, move: Move, seconds: float, dt: float = 0.01) -> None:
    for _ in range(round(seconds / dt)):
        world.robot.drive(move)
        world.step(dt)


def test_forward_covers_v_t():
    w = _world()
    _drive(w, Move.FORWARD, 5.0)
    x, y, th = w.robot.pose
    assert x == pytest.approx(5.0 + 0.2 * 5.0, abs=1e-9)
    assert (y, th) == pytest.approx((5.0, 0.0), abs=1e-9)


@pytest.mark.parametrize("move, sign", [(Move.LEFT, 1), (Move.RIGHT, -1)])
def test_turning_in_place_covers_w_t(move, sign):
    w = _world()
    _drive(w, move, 3.0)
    x, y, th = w.robot.pose
    assert th == pytest.approx(sign * 0.3 * 3.0, abs=1e-9)
    assert (x, y) == pytest.approx((5.0, 5.0), abs=1e-9)


def test_forward_left_follows_an_arc_of_radius_v_over_w():
    w = _world(forward_speed=0.4, turn_rate=0.5)
    _drive(w, Move.FORWARD | Move.LEFT, 2.0, dt=0.001)
    x, y, th = w.robot.pose
    radius = 0.4 / 0.5
    assert th == pytest.approx(1.0, abs=1e-9)
    arc = (5.0 + radius * math.sin(1.0), 5.0 + radius * (1 - math.cos(1.0)))
    assert (x, y) == pytest.approx(arc, abs=2e-3)


def test_none_and_cancelling_turns_stand_still():
    w = _world()
    _drive(w, Move.LEFT | Move.RIGHT, 1.0)
    _drive(w, Move.NONE, 1.0)
    assert w.robot.pose == pytest.approx((5.0, 5.0, 0.0), abs=1e-12)
    assert w.robot.twist(Move.FORWARD | Move.LEFT | Move.RIGHT) == (0.2, 0.0)


def test_speeds_are_validated_and_commands_checked():
    with pytest.raises(ValueError, match="forward_speed.*0"):
        _world(forward_speed=0)
    with pytest.raises(ValueError, match="turn_rate.*nan"):
        _world(turn_rate=float("nan"))
    with pytest.raises(ValueError, match="8"):
        _world().robot.drive(Move(8))


def test_driving_into_a_wall_stops_the_robot_and_counts_one_collision():
    w = _world()
    _drive(w, Move.FORWARD, 30.0)          # 6 m of driving, the wall is 5 m ahead
    x, _, _ = w.robot.pose
    assert w.collisions == 1               # pressing on is the same contact
    # the body sinks no more than slop + one step's travel into the wall
    assert 10.0 - pioneer.BODY_FRONT_M < x < 10.0 - pioneer.BODY_FRONT_M + 0.0035


def test_turning_against_a_wall_is_blocked_and_stays_one_contact():
    w = _world()
    _drive(w, Move.FORWARD, 30.0)
    _drive(w, Move.LEFT, 5.0)              # the rear corners swing into the wall
    x, _, _ = w.robot.pose
    assert w.collisions == 1
    assert x < 10.0 - pioneer.BODY_FRONT_M  # pushed back off the wall, not through it


def test_each_new_contact_is_a_collision():
    w = _world()
    for _ in range(2):
        _drive(w, Move.FORWARD, 30.0)      # into the wall ahead,
        w.robot.body.position = 5.0, 5.0   # lifted back to the middle of the room,
        _drive(w, Move.NONE, 0.1)          # where the contact ends
    assert w.collisions == 2
