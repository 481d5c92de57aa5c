"""Ray casting and body clearance against wall segments."""

import math

import numpy as np
import pytest

from sim.world import pioneer
from sim.world.clearance import MinClearance, box_clearance
from sim.world.geometry import Walls, cast_rays

BOX = Walls([[0, 0, 4, 0], [4, 0, 4, 3], [4, 3, 0, 3], [0, 3, 0, 0]])


def _dirs(*deg):
    a = np.radians(deg)
    return np.column_stack([np.cos(a), np.sin(a)])


def test_rays_from_one_origin_hit_the_walls_at_known_distances():
    d = cast_rays(BOX, np.array([[1.0, 1.0]]), _dirs(0, 90, 180, -90, 45), 9.0)
    np.testing.assert_allclose(d, [3.0, 2.0, 1.0, 1.0, 2.0 * math.sqrt(2)])


def test_rays_with_their_own_origins():
    origins = np.array([[1.0, 1.0], [3.0, 2.0]])
    np.testing.assert_allclose(cast_rays(BOX, origins, _dirs(0, 0), 9.0), [3.0, 1.0])


def test_miss_parallel_behind_and_range_cap():
    wall = Walls([[1, -1, 1, 1]])
    origin = np.array([[0.0, 0.0]])
    # beside the segment, parallel to it, pointing away, and beyond a 0.5 m range
    d = cast_rays(wall, origin, _dirs(80, 90, 180, 0), np.array([9, 9, 9, 0.5]))
    np.testing.assert_allclose(d, [9.0, 9.0, 9.0, 0.5])
    assert np.isinf(cast_rays(wall, origin, _dirs(180), np.inf)).all()


def test_walls_refuse_bad_segments():
    with pytest.raises(ValueError, match="zero length"):
        Walls([[0, 0, 1, 0], [2, 2, 2, 2]])
    with pytest.raises(ValueError, match=r"\(S, 4\)"):
        Walls([[0, 0, 1]])


def test_box_clearance_facing_and_beside_a_wall():
    # centre 1 m from the east wall (x = 4), facing it: the front face is 1 - 0.210 m away
    assert box_clearance(BOX, (3.0, 1.5, 0.0)) == pytest.approx(1.0 - pioneer.BODY_FRONT_M)
    # facing west: the rear face is nearest
    assert box_clearance(BOX, (3.0, 1.5, math.pi)) == pytest.approx(1.0 - pioneer.BODY_REAR_M)
    # 0.5 m from the south wall, parallel to it: the side
    assert box_clearance(BOX, (2.0, 0.5, 0.0)) == pytest.approx(0.5 - pioneer.BODY_WIDTH_M / 2)


def test_box_clearance_is_zero_when_a_wall_crosses_the_body():
    # a wall through the middle of the body, both of its ends outside it
    assert box_clearance(Walls([[-1, 0.05, 1, 0.05]]), (0.0, 0.0, 0.3)) == 0.0


def test_box_clearance_to_a_wall_end():
    # a wall end straight ahead of the nose: end-to-box distance
    assert box_clearance(Walls([[1.0, 0.0, 2.0, 0.0]]), (0.0, 0.0, 0.0)) == pytest.approx(
        1.0 - pioneer.BODY_FRONT_M)


def test_min_clearance_skips_poses_but_matches_the_exact_minimum():
    rng = np.random.default_rng(1)
    steps = rng.normal(0, [0.01, 0.01, 0.02], (3000, 3)).cumsum(axis=0)
    poses = [(2.0 + x, 1.5 + y, th) for x, y, th in np.clip(steps, -0.9, 0.9)]
    tracker = MinClearance(BOX)
    for pose in poses:
        tracker.update(pose)
    assert tracker.minimum == pytest.approx(min(box_clearance(BOX, p) for p in poses), abs=1e-12)
    assert tracker.measured < len(poses) / 2
