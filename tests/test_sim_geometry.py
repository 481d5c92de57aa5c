"""Ray casting and body clearance against wall segments."""

import math

import numpy as np
import pytest

from model.frame import Side
from sim.world import pioneer
from sim.world.arena import load_arena
from sim.world.clearance import MinClearance, box_clearance
from sim.world.geometry import Walls, cast_rays, sector_distance
from sim.world.laser import side_all_round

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


def test_sector_distance_by_hand():
    wall = Walls([[-5.0, 1.0, 5.0, 1.0]])                # y = 1, from x = -5 to 5
    origin = np.array([[0.0, 0.0]])
    # 0-45 degrees: the wall's nearest point (90 degrees) is outside; the 45-degree edge crosses
    # the wall at sqrt(2)
    assert sector_distance(wall, origin, np.array([0.0]), math.pi / 4) == \
        pytest.approx([math.sqrt(2)])
    # 60-120 degrees holds the nearest point (0, 1)
    assert sector_distance(wall, origin, np.array([math.pi / 3]), math.pi / 3) == \
        pytest.approx([1.0])
    # 180-225 degrees looks away from it: nothing
    assert sector_distance(wall, origin, np.array([math.pi]), math.pi / 4) == [math.inf]
    # from (7, 0) the nearest point is the end (5, 1), at 153.4 degrees, inside 90-170; the
    # 170-degree edge crosses the wall 5.76 m away
    assert sector_distance(wall, np.array([[7.0, 0.0]]), np.array([math.pi / 2]),
                           math.radians(80)) == pytest.approx([math.hypot(2.0, 1.0)])
    with pytest.raises(ValueError, match="width"):
        sector_distance(wall, origin, np.array([0.0]), math.pi)


def test_sector_distance_is_the_minimum_of_a_fine_scan():
    walls = load_arena("exp1").walls
    rng = np.random.default_rng(1)
    origins = np.column_stack([rng.uniform(0.3, 11.7, 60), rng.uniform(0.3, 5.7, 60)])
    first = rng.uniform(-math.pi, math.pi, 60)
    width = math.radians(150)
    exact = sector_distance(walls, origins, first, width)
    bearings = np.linspace(0.0, width, 15001)            # every 0.01 degrees
    for o, f, d in zip(origins, first, exact):
        scan = cast_rays(walls, o[None], np.column_stack([np.cos(f + bearings),
                                                          np.sin(f + bearings)]), np.inf)
        assert d <= scan.min() + 1e-12 and scan.min() - d < 1e-3


def test_side_all_round_sees_the_wall_end_behind_the_laser():
    # following right, heading east 0.5 m north of a wall's end at the origin (the wall runs
    # south from it): the end is 1.134 m from the laser at -153.8 degrees, behind the laser's
    # field, where the side region sees only the wall 1.6 m to the right
    walls = Walls([[0.0, 0.0, 0.0, -5.0], [-3.0, -1.1, 9.0, -1.1]])
    x, y, h = np.array([1.0]), np.array([0.5]), np.array([0.0])
    d = side_all_round(walls, x, y, h, Side.RIGHT)
    assert d == pytest.approx([math.hypot(1.0 + pioneer.LASER_X_M, 0.5)])
    # following left, both walls lie on the other side: only the 2-m clamp
    assert side_all_round(walls, x, y, h, Side.LEFT) == pytest.approx([2.0])
    # heading north, the end is behind on the left (-152.6 degrees, 120-270 is the left's)
    d = side_all_round(walls, x, y, np.array([math.pi / 2]), Side.LEFT)
    assert d == pytest.approx([math.hypot(1.0, 0.5 + pioneer.LASER_X_M)])
    # many poses are taken a part at a time: each part gives what a pose alone gives
    n = 120_001
    d = side_all_round(walls, np.full(n, 1.0), np.full(n, 0.5), np.zeros(n), Side.RIGHT)
    assert d.shape == (n,) and np.all(d == side_all_round(walls, x, y, h, Side.RIGHT)[0])
