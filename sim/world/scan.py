"""One physics step's sensing compiled: the laser's 361 beams and the sonars' cone rays cast
against the arena's static walls, noise added, reduced to the region minima and the closest
sonar, in one call.

It computes what `sim.world.sensors.Sensors.read` computes with numpy
(`sim.world.geometry.cast_rays`: the same ray-segment solution,
``t = cross(a - o, e) / cross(d, e)``, hit when ``t >= 0`` and ``0 <= u <= 1``) and draws the same
noise from the same generator in the same order, so the readings agree to rounding (a test holds
them equal to 1e-9 m). Two things make it fast:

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
from sim.world import pioneer
from sim.world.geometry import Walls, segment_distance
from sim.world.sensors import Reading

__all__ = ["Scanner"]

NOISE_BLOCK_STEPS = 1024     # steps of noise drawn per call of the generator
TIE_M = 1e-9                 # rounding margin of the nearest-wall-first culling (m)


@cached_njit("scan")
def _hit(seg, w, ox, oy, dx, dy):
    """Distance along the ray (ox, oy) + t (dx, dy) to wall ``w`` of ``seg`` (rows ax, ay, ex,
    ey); infinity for a miss."""
    ax, ay, ex, ey = seg[w, 0], seg[w, 1], seg[w, 2], seg[w, 3]
    den = ey * dx - ex * dy                              # cross(d, e)
    t_num = (ax * ey - ay * ex) - (ey * ox - ex * oy)
    u_num = (-ay * dx + ax * dy) + (oy * dx - ox * dy)
    # t = t_num / den >= 0 and 0 <= u = u_num / den <= 1, without dividing (a ray parallel to
    # the wall, den = 0, never hits); the division only for a hit
    if den > 0.0:
        if t_num >= 0.0 and 0.0 <= u_num <= den:
            return t_num / den
    elif den < 0.0:
        if t_num <= 0.0 and den <= u_num <= 0.0:
            return t_num / den
    return math.inf


@cached_njit("scan")
def _nearest_first(seg, px, py, dist, order):
    """The walls' distances from (px, py) into ``dist`` and their indices, nearest first, into
    ``order`` (insertion sort: a dozen walls)."""
    for w in range(seg.shape[0]):
        d = segment_distance(seg[w, 0], seg[w, 1], seg[w, 2], seg[w, 3], px, py)
        j = w
        while j > 0 and dist[j - 1] > d:
            dist[j], order[j] = dist[j - 1], order[j - 1]
            j -= 1
        dist[j], order[j] = d, w


@cached_njit("scan")
def _bearing_interval(seg, w, ox, oy, th, margin):
    """``(lo, hi, every)``: the bearings (rad, relative to the heading ``th``, widened by
    ``margin``) at which wall ``w`` lies seen from the scanner at (ox, oy); a beam whose bearing
    is outside [lo, hi] modulo 2 pi cannot hit it. ``every``: the scanner is on the wall's line
    or at an end, and every beam is to be cast."""
    ax, ay = seg[w, 0] - ox, seg[w, 1] - oy
    bx, by = ax + seg[w, 2], ay + seg[w, 3]
    spread = math.atan2(ax * by - ay * bx, ax * bx + ay * by)   # from end a to end b, (-pi, pi]
    if abs(spread) > math.pi - 1e-6 or min(ax * ax + ay * ay, bx * bx + by * by) < 1e-18:
        return 0.0, 0.0, True
    lo = math.atan2(ay, ax) - th
    lo -= 2.0 * math.pi * math.floor((lo + math.pi) / (2.0 * math.pi))    # into [-pi, pi)
    lo += min(spread, 0.0)
    return lo - margin, lo + abs(spread) + margin, False


@cached_njit("scan")
def _scan(x, y, th, row, seg, laser_x, beam_dir, first, step, margin, bearing_noise,
          range_noise, laser_max, sonar_mount, sonar_reach, sonar_dir, rays_per_cone, sonar_noise,
          sonar_min, sonar_max, regions, front_offset, d_max, laser_out, sonar_out):
    """Laser ranges (noise added, kept in [0, laser_max]) into laser_out, sonar readings (cone
    minimum, noise, kept in [sonar_min, sonar_max]) into sonar_out, the noise from row ``row``
    of each noise block; returns d_left, d_front, d_right (`sim.world.laser.Laser.regions`: beams
    [0, i) right, [i, j) front, [j, 361) left) and the closest sonar
    (`sim.world.sonar.SonarRing.closest`). Each wall is cast against only the beams that face it
    (`_bearing_interval`; ``margin`` covers the bearing noise)."""
    bearing_noise, range_noise, sonar_noise = bearing_noise[row], range_noise[row], sonar_noise[row]
    c, s = math.cos(th), math.sin(th)
    ox, oy = x + laser_x * c, y + laser_x * s
    n_beams = beam_dir.shape[0]
    dxs, dys = np.empty(n_beams), np.empty(n_beams)
    for k in range(n_beams):
        n = bearing_noise[k]
        n2 = n * n
        cn = 1.0 - n2 / 2.0 + n2 * n2 / 24.0
        sn = n * (1.0 - n2 / 6.0 + n2 * n2 / 120.0)
        bx = beam_dir[k, 0] * cn - beam_dir[k, 1] * sn          # bearing + noise
        by = beam_dir[k, 1] * cn + beam_dir[k, 0] * sn
        dxs[k], dys[k] = c * bx - s * by, s * bx + c * by
        laser_out[k] = laser_max
    n_walls = seg.shape[0]
    dist, order = np.empty(n_walls), np.empty(n_walls, np.int64)
    _nearest_first(seg, ox, oy, dist, order)
    for i in range(n_walls):
        # nearest wall first: a beam that has already met a wall nearer than this one's
        # distance (less a rounding margin) cannot meet this one first, and is not cast at it
        w, near = order[i], dist[i] - TIE_M
        lo, hi, every = _bearing_interval(seg, w, ox, oy, th, margin)
        if every:
            for k in range(n_beams):
                if laser_out[k] > near:
                    laser_out[k] = min(laser_out[k], _hit(seg, w, ox, oy, dxs[k], dys[k]))
            continue
        for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):   # beam k's bearing: first + k step
            k0 = max(0, int(math.ceil((lo + shift - first) / step)))
            k1 = min(n_beams, int(math.floor((hi + shift - first) / step)) + 1)
            for k in range(k0, k1):
                if laser_out[k] > near:
                    laser_out[k] = min(laser_out[k], _hit(seg, w, ox, oy, dxs[k], dys[k]))
    for k in range(n_beams):
        laser_out[k] = min(max(laser_out[k] + range_noise[k], 0.0), laser_max)
    # the sonars sit within sonar_reach of the body's centre: a wall farther from the centre
    # than a ray's nearest echo so far plus that reach cannot give a nearer one
    _nearest_first(seg, x, y, dist, order)
    for i in range(sonar_out.shape[0]):
        nearest = sonar_max
        for r in range(i * rays_per_cone, (i + 1) * rays_per_cone):
            mx, my = sonar_mount[r, 0], sonar_mount[r, 1]
            px, py = x + c * mx - s * my, y + s * mx + c * my
            dx = c * sonar_dir[r, 0] - s * sonar_dir[r, 1]
            dy = s * sonar_dir[r, 0] + c * sonar_dir[r, 1]
            for j in range(n_walls):
                if dist[j] - sonar_reach - TIE_M >= nearest:
                    break
                nearest = min(nearest, _hit(seg, order[j], px, py, dx, dy))
        sonar_out[i] = min(max(nearest + sonar_noise[i], sonar_min), sonar_max)
    i, j = regions
    front = max(laser_out[i:j].min() - front_offset, 0.0)
    return (min(laser_out[j:].min(), d_max), min(front, d_max), min(laser_out[:i].min(), d_max),
            np.argmin(sonar_out))


class Scanner:
    """`Sensors.read` for one arena and one noise generator, compiled: ``Scanner(sensors, walls,
    rng).read(pose)`` gives, step after step, the readings ``sensors.read(walls, pose, rng)``
    would, to rounding.

    ``read(pose)`` returns the same `sim.world.sensors.Reading`; the generator must not be drawn
    from by anything else while the scanner is in use (it holds a block of drawn noise). The
    compiled closed-loop step (`sim.step`) calls `_scan` itself with ``next_row()`` and
    ``arguments``."""

    def __init__(self, sensors, walls: Walls, rng: np.random.Generator):
        laser, sonar = sensors.laser, sensors.sonar
        self._rng = rng
        beams, sonars = pioneer.LASER_BEAMS, pioneer.SONAR_POSES.shape[0]
        # (half-width, count) of each noise source, in the order Sensors.read draws them
        self._noise = [(laser.angle_noise_rad, beams), (laser.range_noise_m, beams),
                       (sonar.noise_m, sonars)]
        self._blocks = [np.zeros((NOISE_BLOCK_STEPS, n)) for _, n in self._noise]
        self._uniform = np.empty((NOISE_BLOCK_STEPS, sum(n for half, n in self._noise if half)))
        self._row = NOISE_BLOCK_STEPS
        self.laser, self.sonar = np.empty(beams), np.empty(sonars)    # the last ranges read
        first, step = laser._bearings[0], (laser._bearings[-1] - laser._bearings[0]) / (beams - 1)
        if np.abs(laser._bearings - (first + step * np.arange(beams))).max() > 1e-12:
            raise ValueError("the laser's bearings are not evenly spaced")
        self.arguments = (
            np.ascontiguousarray(np.column_stack([walls.a, walls.e])), pioneer.LASER_X_M,
            np.column_stack([np.cos(laser._bearings), np.sin(laser._bearings)]), first, step,
            laser.angle_noise_rad + 1e-6, *self._blocks[:2], pioneer.LASER_RANGE_M,
            np.ascontiguousarray(sonar._mount),
            float(np.hypot(sonar._mount[:, 0], sonar._mount[:, 1]).max()),
            np.column_stack([np.cos(sonar._bearings), np.sin(sonar._bearings)]),
            sonar.rays_per_cone, self._blocks[2], pioneer.SONAR_MIN_RANGE_M,
            pioneer.SONAR_MAX_RANGE_M, (laser._right.stop, laser._front.stop),
            laser.front_offset_m, D_MAX_M, self.laser, self.sonar)
        """`_scan`'s arguments after ``x, y, th, row``"""

    def next_row(self) -> int:
        """The row of the noise blocks for the next step, drawing a new block when one is used
        up (the sources without noise keep their zeros and draw nothing)."""
        if self._row == NOISE_BLOCK_STEPS:
            u = self._uniform
            self._rng.random(out=u)      # into a buffer drawn once: no new pages a block
            at = 0
            for block, (half, n) in zip(self._blocks, self._noise):
                if half:     # -half + (half - -half) * u, in place (addition commutes)
                    np.multiply(u[:, at:at + n], half - -half, out=block)
                    block += -half
                    at += n
            self._row = 0
        self._row += 1
        return self._row - 1

    def read(self, pose: tuple[float, float, float]):
        """The `Reading` at ``pose = (x_m, y_m, heading_rad)``; a pose that is not finite raises."""
        x, y, th = pose
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise ValueError(f"pose must be three finite numbers, not {pose!r}")
        d_left, d_front, d_right, closest = _scan(x, y, th, self.next_row(), *self.arguments)
        return Reading(d_left, d_front, d_right, int(closest), self.laser.copy(),
                       self.sonar.copy())
