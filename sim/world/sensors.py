"""The robot's sensing for one physics step: laser and sonar rays cast together, then reduced to
what the controller's ``SensorFrame`` carries (Fig. 16).

The laser's 361 beams and the sonars' cone rays go to ``cast_rays`` as one bundle: one array
operation per step instead of two. Laser beams that miss read 9 m, sonar rays 5 m. ``read`` is
the reference; the closed loop reads through `sim.world.scan.Scanner`, the same readings compiled.
"""

from __future__ import annotations

from typing import NamedTuple

import math

import numpy as np

from sim.world import pioneer
from sim.world.geometry import Walls, cast_rays
from sim.world.laser import Laser
from sim.world.sonar import SonarRing

__all__ = ["Sensors", "Reading"]


class Reading(NamedTuple):
    """One step's sensing: the region minima (m, clamped at 2 m), the closest sonar (0-15), and
    the raw laser (361) and sonar (16) ranges."""
    d_left: float
    d_front: float
    d_right: float
    closest_sonar: int
    laser: np.ndarray
    sonar: np.ndarray


class Sensors:
    """Laser and sonar ring read together.

    Parameters (keyword-only): ``laser`` (a ``Laser``) and ``sonar`` (a ``SonarRing``), by
    default with their default settings."""

    def __init__(self, *, laser: Laser | None = None, sonar: SonarRing | None = None):
        if laser is not None and not isinstance(laser, Laser):
            raise TypeError(f"laser must be a sim.world.laser.Laser, not {laser!r}")
        if sonar is not None and not isinstance(sonar, SonarRing):
            raise TypeError(f"sonar must be a sim.world.sonar.SonarRing, not {sonar!r}")
        self.laser = laser if laser is not None else Laser()
        self.sonar = sonar if sonar is not None else SonarRing()
        self._n_laser = pioneer.LASER_BEAMS
        self._max_range = np.concatenate([
            np.full(pioneer.LASER_BEAMS, pioneer.LASER_RANGE_M),
            np.full(pioneer.SONAR_POSES.shape[0] * self.sonar.rays_per_cone,
                    pioneer.SONAR_MAX_RANGE_M)])

    def read(self, walls: Walls, pose: tuple[float, float, float],
             rng: np.random.Generator) -> Reading:
        """Sense the walls from ``pose = (x_m, y_m, heading_rad)``; noise drawn from ``rng``. A
        pose that is not finite raises."""
        if not all(math.isfinite(v) for v in pose):
            raise ValueError(f"pose must be three finite numbers, not {pose!r}")
        laser_o, laser_d = self.laser.rays(pose, rng)
        sonar_o, sonar_d = self.sonar.rays(pose)
        hits = cast_rays(walls, np.concatenate([laser_o, sonar_o]),
                         np.concatenate([laser_d, sonar_d]), self._max_range)
        return self.reading(self.laser.ranges(hits[:self._n_laser], rng),
                            self.sonar.ranges(hits[self._n_laser:], rng))

    def reading(self, laser: np.ndarray, sonar: np.ndarray) -> Reading:
        """The `Reading` of the laser's (361) and the sonars' (16) ranges."""
        d_left, d_front, d_right = self.laser.regions(laser)
        return Reading(d_left, d_front, d_right, self.sonar.closest(sonar), laser, sonar)
