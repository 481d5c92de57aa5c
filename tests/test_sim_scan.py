"""The compiled sensing step (`sim.scan.Scanner`) against the numpy reference
(`sim.sensors.Sensors.read`): the same readings, to 1e-9 m, on 10 000 random poses in every
arena, with the noise drawn from two generators of the same seed, and with the noise off."""

import math

import numpy as np
import pytest

from sim.arena import known_arenas, load_arena
from sim.laser import Laser
from sim.loop import sensor_rng
from sim.scan import NOISE_BLOCK_STEPS, Scanner
from sim.sensors import Sensors
from sim.sonar import SonarRing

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
