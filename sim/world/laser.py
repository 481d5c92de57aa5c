"""The front laser (SICK LMS200) and its three region minima dright, dfront, dleft (Fig. 18).

361 beams every half degree from the robot's right (-90 degrees) to its left (+90), from the
mount 18 mm ahead of the centre of rotation, 9 m range (``sim.world.pioneer``). Each beam gets
MobileSim's noise: a uniform bearing error of +-``angle_noise_rad`` and a uniform range error of
+-``range_noise_m``, drawn from the caller's seeded generator. The paper does not give the region
boundaries; ours are two bearings, by default -30 and +30 degrees::

    dright: [-90, -30)    dfront: [-30, +30]    dleft: (+30, +90]

and each region reports its smallest range, clamped at 2 m (Sec. IV; ``model.frame.D_MAX_M``).
The front region reports its minimum less ``front_offset_m`` (subtracted before the clamp).
The paper's 0.9 m is "an acceptable distance from the front of the robot" (Sec. III-A), which is
``FRONT_OF_BODY_M`` = 0.192 m ahead of the laser; the default, ``FRONT_OFFSET_M`` = 0.3 m, reads
dfront from 0.108 m ahead of the body, so that the robot, whose layer 4 names a new situation
seconds after layer 1, starts a turn at a wall early enough to come out of it inside the band
(a departure, with its measured effect in docs/model.md). 0 gives the distance from the laser.
With these, a wall 1 m to the side (the band centre) is seen 2 m from the laser by the edge beam
of the front region, 1.7 m less the offset: far, so the front region does not take the wall being
followed for one ahead.
"""

from __future__ import annotations

import math

import numpy as np

from model.frame import D_MAX_M, Side
from sim.world import pioneer
from sim.world.geometry import Walls, sector_distance

__all__ = ["Laser", "REGION_BOUNDARIES_DEG", "FRONT_OF_BODY_M", "FRONT_OFFSET_M",
           "side_all_round"]

REGION_BOUNDARIES_DEG = (-30.0, 30.0)
_POSES_AT_ONCE = 50_000   # side_all_round's arrays are poses x walls: bounded for long runs
FRONT_OF_BODY_M = pioneer.BODY_FRONT_M - pioneer.LASER_X_M   # laser to the front of the body
FRONT_OFFSET_M = 0.3   # CHOICE (docs/model.md, the `front_offset` row): dfront from 0.108 m ahead
                       # of the body's front, so the front-near class (dfront < 0.9 m) begins
                       # with a wall 1.2 m from the laser


def _non_negative(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0:
        raise ValueError(f"{name} must be a non-negative finite number, not {value!r}")
    return float(value)


class Laser:
    """Laser scanner and region minima.

    Parameters (keyword-only)
    -------------------------
    boundaries_deg : (right_front, front_left) bearings, -90 < a < b < 90; default (-30, 30).
    range_noise_m : half-width of the uniform range noise, default 0.005 (MobileSim).
    angle_noise_rad : half-width of the uniform bearing noise, default 0.0007 (MobileSim).
    front_offset_m : subtracted from the front region's minimum (floored at 0), default
        ``FRONT_OFFSET_M``; ``FRONT_OF_BODY_M`` gives the distance from the front of the body
        (the paper's), 0 the distance from the laser."""

    def __init__(self, *, boundaries_deg: tuple[float, float] = REGION_BOUNDARIES_DEG,
                 range_noise_m: float = pioneer.LASER_RANGE_NOISE_M,
                 angle_noise_rad: float = pioneer.LASER_ANGLE_NOISE_RAD,
                 front_offset_m: float = FRONT_OFFSET_M):
        try:
            lo, hi = (float(b) for b in boundaries_deg)
        except (TypeError, ValueError):
            raise ValueError(f"boundaries_deg must be two bearings in degrees, "
                             f"not {boundaries_deg!r}") from None
        if not pioneer.LASER_FIRST_DEG < lo < hi < pioneer.LASER_LAST_DEG:
            raise ValueError(f"boundaries_deg must satisfy -90 < right_front < front_left < 90, "
                             f"not {boundaries_deg!r}")
        self.boundaries_deg = (lo, hi)
        self.range_noise_m = _non_negative("range_noise_m", range_noise_m)
        self.angle_noise_rad = _non_negative("angle_noise_rad", angle_noise_rad)
        self.front_offset_m = _non_negative("front_offset_m", front_offset_m)
        if self.front_offset_m >= D_MAX_M:
            raise ValueError(f"front_offset_m must be below {D_MAX_M} m, not {front_offset_m!r}")
        self.bearings_deg = np.linspace(pioneer.LASER_FIRST_DEG, pioneer.LASER_LAST_DEG,
                                        pioneer.LASER_BEAMS)
        self._bearings = np.radians(self.bearings_deg)
        # Bearings ascend, so each region is a slice: right [:i), front [i:j), left [j:).
        i = int(np.searchsorted(self.bearings_deg, lo, side="left"))
        j = int(np.searchsorted(self.bearings_deg, hi, side="right"))
        self._right, self._front, self._left = slice(0, i), slice(i, j), slice(j, None)

    def rays(self, pose: tuple[float, float, float],
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """World-frame ray origins and unit directions of the 361 beams, right to left, bearing
        noise included: both (361, 2)."""
        x, y, th = pose
        angles = th + self._bearings
        if self.angle_noise_rad:
            angles = angles + rng.uniform(-self.angle_noise_rad, self.angle_noise_rad, angles.size)
        origin = (x + pioneer.LASER_X_M * math.cos(th), y + pioneer.LASER_X_M * math.sin(th))
        origins = np.broadcast_to(np.array(origin), (angles.size, 2))
        return origins, np.column_stack([np.cos(angles), np.sin(angles)])

    def ranges(self, hits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Beam ranges from the ray-cast distances ``hits``: range noise added, kept in [0, 9] m."""
        if self.range_noise_m:
            hits = hits + rng.uniform(-self.range_noise_m, self.range_noise_m, hits.size)
        return np.clip(hits, 0.0, pioneer.LASER_RANGE_M)

    def regions(self, ranges: np.ndarray) -> tuple[float, float, float]:
        """``(d_left, d_front, d_right)``: the smallest range in each region (the front's less
        ``front_offset_m``, at least 0), clamped at 2 m."""
        front = max(float(ranges[self._front].min()) - self.front_offset_m, 0.0)
        return (min(float(ranges[self._left].min()), D_MAX_M),
                min(front, D_MAX_M),
                min(float(ranges[self._right].min()), D_MAX_M))


def side_all_round(walls: Walls, x: np.ndarray, y: np.ndarray, heading_rad: np.ndarray,
                   follow: Side) -> np.ndarray:
    """The follow side's region as a noise-free laser that also saw behind its field would read
    it, per pose: the nearest wall point from the mount at bearings -180 to -30 degrees
    (following right; 30 to 180 following left), clamped at 2 m. Round a wall's end the end falls
    behind the -90-degree beam, and the side region reads 2 m while the robot may be inside the
    band; this says where it was."""
    h = np.asarray(heading_rad, dtype=float)
    origins = np.column_stack([x + pioneer.LASER_X_M * np.cos(h),
                               y + pioneer.LASER_X_M * np.sin(h)])
    edge = math.radians(REGION_BOUNDARIES_DEG[1] if follow == Side.LEFT
                        else -REGION_BOUNDARIES_DEG[0])
    first = h + edge if follow == Side.LEFT else h - math.pi
    d = np.empty(h.shape)
    for i in range(0, h.size, _POSES_AT_ONCE):
        part = slice(i, i + _POSES_AT_ONCE)
        d[part] = sector_distance(walls, origins[part], first[part], math.pi - edge)
    return np.minimum(d, D_MAX_M)
