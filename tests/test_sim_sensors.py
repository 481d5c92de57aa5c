"""Sensor geometry: a robot at a known pose in a known box reads the known distances."""

import math

import numpy as np
import pytest

from sim.world import pioneer
from sim.world.geometry import Walls
from sim.world.laser import Laser
from sim.world.sensors import Sensors
from sim.world.sonar import SonarRing

# 4 m x 2.5 m box: at (2, 1) heading east the right wall is 1 m away, the left 1.5 m, the front
# (x = 4) 4 - 2 - 0.018 m from the laser.
BOX = Walls([[0, 0, 4, 0], [4, 0, 4, 2.5], [4, 2.5, 0, 2.5], [0, 2.5, 0, 0]])


def _exact() -> Sensors:
    # the raw laser geometry: the front measured from the laser (no front offset)
    return Sensors(laser=Laser(range_noise_m=0, angle_noise_rad=0, front_offset_m=0),
                   sonar=SonarRing(noise_m=0))


def test_laser_regions_and_closest_sonar_heading_east():
    r = _exact().read(BOX, (2.0, 1.0, 0.0), np.random.default_rng(0))
    assert r.d_right == pytest.approx(1.0)
    assert r.d_front == pytest.approx(4.0 - 2.0 - pioneer.LASER_X_M)
    assert r.d_left == pytest.approx(1.5)
    # sonars 7 and 8 both face the right wall square on from y = -0.136: the lower index wins
    assert r.sonar[7] == pytest.approx(1.0 - 0.136) and r.sonar[8] == pytest.approx(1.0 - 0.136)
    assert r.closest_sonar == 7
    assert r.laser.shape == (361,) and r.sonar.shape == (16,)


def test_turned_away_from_the_wall_the_rear_right_sonar_is_closest():
    th = math.radians(10.0)
    r = _exact().read(BOX, (2.0, 1.0, th), np.random.default_rng(0))
    # laser: the -90 degree beam now points 80 degrees below east
    assert r.d_right == pytest.approx((1.0 + pioneer.LASER_X_M * math.sin(th)) / math.cos(th))
    # sonar 8 at (-0.157, -0.136) faces 10 degrees off the wall normal, inside its cone; of its
    # five rays (-15, -7.5, 0, 7.5, 15 degrees) the one at -7.5 is 2.5 degrees off the normal
    assert r.closest_sonar == 8
    normal = 1.0 - 0.157 * math.sin(th) - 0.136 * math.cos(th)
    assert r.sonar[8] == pytest.approx(normal / math.cos(math.radians(2.5)))


def test_distances_clamp_at_2_m_and_sonar_range_limits():
    big = Walls([[-10, -10, 10, -10], [10, -10, 10, 10], [10, 10, -10, 10], [-10, 10, -10, -10]])
    r = _exact().read(big, (0.0, 0.0, 0.0), np.random.default_rng(0))
    assert (r.d_left, r.d_front, r.d_right) == (2.0, 2.0, 2.0)
    assert np.all(r.sonar == pioneer.SONAR_MAX_RANGE_M)
    assert np.all(r.laser == pioneer.LASER_RANGE_M)


def test_noise_is_bounded_and_seeded():
    exact = _exact().read(BOX, (2.0, 1.0, 0.3), np.random.default_rng(0))
    a = Sensors().read(BOX, (2.0, 1.0, 0.3), np.random.default_rng(5))
    b = Sensors().read(BOX, (2.0, 1.0, 0.3), np.random.default_rng(5))
    np.testing.assert_array_equal(a.laser, b.laser)
    np.testing.assert_array_equal(a.sonar, b.sonar)
    assert np.abs(a.sonar - exact.sonar).max() <= 0.01 + 1e-12
    assert not np.array_equal(a.laser, exact.laser)
    ranged = Sensors(laser=Laser(angle_noise_rad=0)).read(BOX, (2.0, 1.0, 0.3),
                                                          np.random.default_rng(5))
    assert 0.004 < np.abs(ranged.laser - exact.laser).max() <= 0.005 + 1e-12


@pytest.mark.parametrize("bad", [(-30, -40), (-95, 30), (10,), "front"])
def test_laser_refuses_bad_region_boundaries(bad):
    with pytest.raises(ValueError, match="boundaries_deg"):
        Laser(boundaries_deg=bad)


def test_sensor_settings_are_validated():
    with pytest.raises(ValueError, match="-1"):
        Laser(range_noise_m=-1)
    with pytest.raises(ValueError, match="rays_per_cone.*4"):
        SonarRing(rays_per_cone=4)
    with pytest.raises(TypeError, match="laser"):
        Sensors(laser="sick")


def test_region_boundaries_are_configurable():
    laser = Laser(boundaries_deg=(-60, 60), range_noise_m=0, angle_noise_rad=0, front_offset_m=0)
    r = Sensors(laser=laser, sonar=SonarRing(noise_m=0)).read(BOX, (2.0, 1.0, 0.0),
                                                              np.random.default_rng(0))
    # the front region now reaches -60 degrees, whose beam meets the right wall at 1/sin(60)
    assert r.d_front == pytest.approx(1.0 / math.sin(math.radians(60)))


def test_front_offset_measures_the_front_from_the_body():
    from sim.world.laser import FRONT_OF_BODY_M
    assert FRONT_OF_BODY_M == pytest.approx(pioneer.BODY_FRONT_M - pioneer.LASER_X_M)
    body = Laser(range_noise_m=0, angle_noise_rad=0, front_offset_m=FRONT_OF_BODY_M)
    r = Sensors(laser=body, sonar=SonarRing(noise_m=0)).read(BOX, (2.0, 1.0, 0.0),
                                                             np.random.default_rng(0))
    # the front wall is 2 m from the centre: 2 - BODY_FRONT_M from the body; the sides unchanged
    assert r.d_front == pytest.approx(2.0 - pioneer.BODY_FRONT_M)
    assert (r.d_left, r.d_right) == (pytest.approx(1.5), pytest.approx(1.0))
    # against the wall the offset floors at 0; far off it the clamp at 2 m still holds
    touching = body.regions(np.full(361, 0.1))
    assert touching[1] == 0.0
    assert body.regions(np.full(361, 9.0)) == (2.0, 2.0, 2.0)


@pytest.mark.parametrize("bad", [-0.1, 2.0, float("nan")])
def test_front_offset_is_validated(bad):
    with pytest.raises(ValueError, match="front_offset_m"):
        Laser(front_offset_m=bad)
