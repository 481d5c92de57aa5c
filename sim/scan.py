"""One physics step's sensing compiled: the laser's 361 beams and the sonars' cone rays cast
against the arena's static walls, noise added, reduced to the region minima and the closest
sonar, in one call.

It computes what `sim.sensors.Sensors.read` computes with numpy (`sim.geometry.cast_rays`: the
same ray-segment solution, ``t = cross(a - o, e) / cross(d, e)``, hit when ``t >= 0`` and
``0 <= u <= 1``) and draws the same noise from the same generator in the same order, so the
readings agree to rounding (a test holds them equal to 1e-9 m). Two things make it fast:

* the noise of many steps is drawn at once (``Generator.random`` of a block, scaled as
  ``Generator.uniform`` scales it: ``low + (high - low) * u``), in the order ``read`` draws it
  step by step: laser bearings, laser ranges, sonar ranges;
* a beam's direction is its bearing's unit vector, precomputed, turned by the heading and by
  its bearing noise; the noise's cosine and sine come from their Taylor series (the noise is
  below 1e-3 rad, so three terms are exact to double precision): no trigonometry per beam.
"""

from __future__ import annotations

import math

import numpy as np

from model.frame import D_MAX_M
from model.jit import cached_njit
from sim import pioneer
from sim.geometry import Walls
from sim.sensors import Reading

__all__ = ["Scanner"]

NOISE_BLOCK_STEPS = 1024     # steps of noise drawn per call of the generator


@cached_njit("scan")
def _cast(seg, ox, oy, dx, dy, max_range):
    """Distance along the ray (ox, oy) + t (dx, dy) to the first wall of ``seg`` (rows ax, ay,
    ex, ey), capped at max_range."""
    best = max_range
    for s in range(seg.shape[0]):
        ax, ay, ex, ey = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
        den = ey * dx - ex * dy                          # cross(d, e)
        t_num = (ax * ey - ay * ex) - (ey * ox - ex * oy)
        u_num = (-ay * dx + ax * dy) + (oy * dx - ox * dy)
        # t = t_num / den >= 0 and 0 <= u = u_num / den <= 1, without dividing (a ray parallel
        # to the wall, den = 0, never hits); the division only for a hit
        if den > 0.0:
            hit = t_num >= 0.0 and 0.0 <= u_num <= den
        elif den < 0.0:
            hit = t_num <= 0.0 and den <= u_num <= 0.0
        else:
            hit = False
        if hit:
            t = t_num / den
            if t < best:
                best = t
    return best


@cached_njit("scan")
def _scan(seg, x, y, th, laser_x, beam_dir, bearing_noise, range_noise, laser_max,
          sonar_mount, sonar_dir, rays_per_cone, sonar_noise, sonar_min, sonar_max,
          regions, front_offset, d_max, laser_out, sonar_out):
    """Laser ranges (noise added, kept in [0, laser_max]) into laser_out, sonar readings (cone
    minimum, noise, kept in [sonar_min, sonar_max]) into sonar_out; returns d_left, d_front,
    d_right (`sim.laser.Laser.regions`: beams [0, i) right, [i, j) front, [j, 361) left) and
    the closest sonar (`sim.sonar.SonarRing.closest`)."""
    c, s = math.cos(th), math.sin(th)
    ox, oy = x + laser_x * c, y + laser_x * s
    for k in range(beam_dir.shape[0]):
        n = bearing_noise[k]
        n2 = n * n
        cn = 1.0 - n2 / 2.0 + n2 * n2 / 24.0
        sn = n * (1.0 - n2 / 6.0 + n2 * n2 / 120.0)
        bx = beam_dir[k, 0] * cn - beam_dir[k, 1] * sn          # bearing + noise
        by = beam_dir[k, 1] * cn + beam_dir[k, 0] * sn
        d = _cast(seg, ox, oy, c * bx - s * by, s * bx + c * by, laser_max) + range_noise[k]
        laser_out[k] = min(max(d, 0.0), laser_max)
    for i in range(sonar_out.shape[0]):
        nearest = sonar_max
        for r in range(i * rays_per_cone, (i + 1) * rays_per_cone):
            mx, my = sonar_mount[r, 0], sonar_mount[r, 1]
            nearest = min(nearest, _cast(seg, x + c * mx - s * my, y + s * mx + c * my,
                                         c * sonar_dir[r, 0] - s * sonar_dir[r, 1],
                                         s * sonar_dir[r, 0] + c * sonar_dir[r, 1], sonar_max))
        sonar_out[i] = min(max(nearest + sonar_noise[i], sonar_min), sonar_max)
    i, j = regions
    front = max(laser_out[i:j].min() - front_offset, 0.0)
    return (min(laser_out[j:].min(), d_max), min(front, d_max), min(laser_out[:i].min(), d_max),
            np.argmin(sonar_out))


class Scanner:
    """`Sensors.read` for one arena and one noise generator, compiled: ``Scanner(sensors, walls,
    rng).read(pose)`` gives, step after step, the readings ``sensors.read(walls, pose, rng)``
    would, to rounding.

    ``read(pose)`` returns the same `sim.sensors.Reading`; the generator must not be drawn from
    by anything else while the scanner is in use (it holds a block of drawn noise)."""

    def __init__(self, sensors, walls: Walls, rng: np.random.Generator):
        laser, sonar = sensors.laser, sensors.sonar
        self._sensors = sensors
        self._seg = np.ascontiguousarray(np.column_stack([walls.a, walls.e]))
        self._beam_dir = np.column_stack([np.cos(laser._bearings), np.sin(laser._bearings)])
        self._sonar_mount = np.ascontiguousarray(sonar._mount)
        self._sonar_dir = np.column_stack([np.cos(sonar._bearings), np.sin(sonar._bearings)])
        self._rng = rng
        beams, sonars = pioneer.LASER_BEAMS, pioneer.SONAR_POSES.shape[0]
        # (half-width, count) of each noise source, in the order Sensors.read draws them
        self._noise = [(laser.angle_noise_rad, beams), (laser.range_noise_m, beams),
                       (sonar.noise_m, sonars)]
        self._zeros = {n: np.zeros(n) for _, n in self._noise}
        self._block: list[np.ndarray] = []
        self._row = NOISE_BLOCK_STEPS
        self._beams, self._sonars = beams, sonars
        self._rays_per_cone = sonar.rays_per_cone
        self._regions = (laser._right.stop, laser._front.stop)
        self._front_offset = laser.front_offset_m

    def _draw(self) -> None:
        width = sum(n for half, n in self._noise if half)
        u = self._rng.random((NOISE_BLOCK_STEPS, width))
        self._block, at = [], 0
        for half, n in self._noise:
            if half:
                self._block.append(-half + (half - -half) * u[:, at:at + n])
                at += n
            else:
                self._block.append(None)
        self._rows = [tuple(b[k] if b is not None else self._zeros[n]
                            for b, (_, n) in zip(self._block, self._noise))
                      for k in range(NOISE_BLOCK_STEPS)]
        self._row = 0

    def read(self, pose: tuple[float, float, float]):
        """The `Reading` at ``pose = (x_m, y_m, heading_rad)``; a pose that is not finite raises."""
        x, y, th = pose
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise ValueError(f"pose must be three finite numbers, not {pose!r}")
        if self._row == NOISE_BLOCK_STEPS:
            self._draw()
        row = self._row
        self._row += 1
        bearing, rng_noise, sonar_noise = self._rows[row]
        laser, sonar = np.empty(self._beams), np.empty(self._sonars)
        d_left, d_front, d_right, closest = _scan(
            self._seg, x, y, th, pioneer.LASER_X_M, self._beam_dir, bearing, rng_noise,
            pioneer.LASER_RANGE_M, self._sonar_mount, self._sonar_dir, self._rays_per_cone,
            sonar_noise, pioneer.SONAR_MIN_RANGE_M, pioneer.SONAR_MAX_RANGE_M, self._regions,
            self._front_offset, D_MAX_M, laser, sonar)
        return Reading(d_left, d_front, d_right, int(closest), laser, sonar)
