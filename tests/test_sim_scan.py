"""The compiled sensing step (`sim.world.scan.Scanner`) against the numpy reference
(`sim.world.sensors.Sensors.read`): the same readings, to 1e-9 m, on 10 000 random poses in every
arena, with the noise drawn from two generators of the same seed, and with the noise off."""

import math

import numpy as np
import pytest

from sim.loop import sensor_rng
from sim.world.arena import known_arenas, load_arena
from sim.world.laser import Laser
from sim.world.scan import NOISE_BLOCK_STEPS, Scanner
from sim.world.sensors import Sensors
from sim.world.sonar import SonarRing

POSES = 10_000


def _poses(arena, n, seed):
    """Random poses anywhere in the arena's bounding box, inside walls or not, every heading."""
    g = np.random.default_rng(seed)
    x0, y0, x1, y1 = arena.bounds()
    return np.column_stack([g.uniform(x0 - 0.5, x1 + 0.5, n), g.uniform(y0 - 0.5, y1 + 0.5, n),
                            g.uniform(-2 * math.pi, 2 * math.pi, n)])


def _worst(sensors, arena, poses, seed):
    reference, scanner = sensor_rng(seed), Scanner(sensors, arena.walls, sensor_rng(seed))
    worst, sonar_differs = 0.0, 0
    for pose in map(tuple, poses):
        a, b = sensors.read(arena.walls, pose, reference), scanner.read(pose)
        worst = max(worst, float(np.abs(a.laser - b.laser).max()),
                    float(np.abs(a.sonar - b.sonar).max()),
                    *(abs(p - q) for p, q in zip(a[:3], b[:3])))
        sonar_differs += a.closest_sonar != b.closest_sonar
    return worst, sonar_differs


@pytest.mark.parametrize("name", known_arenas())
def test_the_compiled_readings_equal_the_reference(name):
    arena = load_arena(name)
    worst, sonar_differs = _worst(Sensors(), arena, _poses(arena, POSES, 1), seed=7)
    assert POSES > NOISE_BLOCK_STEPS            # several blocks of drawn noise
    assert worst <= 1e-9 and sonar_differs == 0, (worst, sonar_differs)


def test_without_noise_and_with_one_ray_per_cone():
    arena = load_arena("exp3")
    sensors = Sensors(laser=Laser(range_noise_m=0, angle_noise_rad=0, front_offset_m=0.192),
                      sonar=SonarRing(rays_per_cone=1, noise_m=0))
    worst, sonar_differs = _worst(sensors, arena, _poses(arena, 2000, 2), seed=0)
    assert worst <= 1e-9 and sonar_differs == 0, (worst, sonar_differs)


@pytest.mark.parametrize("bad", [(math.nan, 1.0, 0.0), (1.0, math.inf, 0.0), (1.0, 1.0, -math.inf)])
def test_a_pose_that_is_not_finite_raises(bad):
    arena, sensors = load_arena("exp1"), Sensors()
    with pytest.raises(ValueError, match="finite"):
        Scanner(sensors, arena.walls, sensor_rng(0)).read(bad)
    with pytest.raises(ValueError, match="finite"):
        sensors.read(arena.walls, bad, sensor_rng(0))


def _on_the_walls(arena, off_m):
    """Poses with the scanner on each wall's line (its ends, beyond them) or ``off_m`` beside
    it, at 13 headings, and with a wall's end straight ahead or behind (bearing +-pi)."""
    from sim.world.pioneer import LASER_X_M
    poses = []
    for (ax, ay), (ex, ey) in zip(arena.walls.a, arena.walls.e):
        nx, ny = -ey / math.hypot(ex, ey), ex / math.hypot(ex, ey)
        for f in (0.0, 1.0, 1.5, -0.5):
            px, py = ax + f * ex + off_m * nx, ay + f * ey + off_m * ny
            for th in np.linspace(-math.pi, math.pi, 13):
                poses.append((px - LASER_X_M * math.cos(th), py - LASER_X_M * math.sin(th), th))
        for th in (math.atan2(ey, ex), math.atan2(ey, ex) + math.pi):
            poses.append((ax - 0.7 * math.cos(th), ay - 0.7 * math.sin(th), th))
    return np.array(poses)


def test_each_wall_is_cast_against_every_beam_that_could_hit_it():
    """The scanner tests each wall against only the beams that face it (`sim.world.scan._bearing_interval`,
    widened by the bearing noise). Where that is decided at its limits - the scanner on a wall's
    line or at its end, an end at bearing +-pi - the readings are bit for bit those of casting
    every beam against every wall (a margin wider than a turn)."""
    from sim.world.scan import _scan
    arena = load_arena("exp3")
    poses = _on_the_walls(arena, 0.0)
    culled = Scanner(Sensors(), arena.walls, sensor_rng(3))
    every = Scanner(Sensors(), arena.walls, sensor_rng(3))
    args = list(every.arguments)
    assert args[5] == culled.arguments[5] and 6e-4 < args[5] < 1e-3   # the margin: the noise
    args[5] = 10.0
    for pose in map(tuple, poses):
        a = _scan(*pose, culled.next_row(), *culled.arguments)
        b = _scan(*pose, every.next_row(), *args)
        assert a == b and np.array_equal(culled.laser, every.laser), pose
    assert len(poses) > 500


def test_the_scanner_beside_a_wall_and_its_ends():
    """A millimetre off each wall's line the readings equal the reference's (exactly on it
    grazing rays decide hit or miss by rounding, differently in the two formulas)."""
    arena = load_arena("exp3")
    for off in (1e-3, -1e-3):
        worst, sonar_differs = _worst(Sensors(), arena, _on_the_walls(arena, off), seed=3)
        assert worst <= 1e-9 and sonar_differs == 0, (off, worst, sonar_differs)
