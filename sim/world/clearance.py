"""How close the robot's body comes to the walls: the exact distance, and its minimum over a run.

The body is the rectangle of ``sim.world.pioneer`` (x in [-rear, front], y in [-half_width,
half_width] in the robot frame). ``box_clearance`` is the exact distance from it to the nearest
wall; ``MinClearance`` keeps the smallest value over a run, measuring only when the robot may have
come closer than ever before.
"""

from __future__ import annotations

import math

import numpy as np

from model.jit import cached_njit
from sim.world import pioneer
from sim.world.geometry import Walls, segment_distance

__all__ = ["box_clearance", "MinClearance"]

_FRONT, _REAR, _HALF = pioneer.BODY_FRONT_M, pioneer.BODY_REAR_M, pioneer.BODY_WIDTH_M / 2
_CORNERS = np.array([[-_REAR, -_HALF], [_FRONT, -_HALF], [_FRONT, _HALF], [-_REAR, _HALF]])


@cached_njit("clearance")
def _box_clearance(a, e, x, y, th):
    """`box_clearance` of the walls with starts ``a`` and extents ``e`` (rows x, y)."""
    c, s = math.cos(th), math.sin(th)
    best = math.inf
    for i in range(a.shape[0]):
        px, py = a[i, 0] - x, a[i, 1] - y                          # the wall in the robot frame
        ax, ay = c * px + s * py, -s * px + c * py
        ex, ey = c * e[i, 0] + s * e[i, 1], -s * e[i, 0] + c * e[i, 1]
        bx, by = ax + ex, ay + ey
        dist = min(_end_to_box(ax, ay), _end_to_box(bx, by))
        side_min, side_max = math.inf, -math.inf                   # corners against the wall line
        for k in range(4):
            cx, cy = _CORNERS[k, 0], _CORNERS[k, 1]
            dist = min(dist, segment_distance(ax, ay, ex, ey, cx, cy))
            side = (cx - ax) * ey - (cy - ay) * ex
            side_min, side_max = min(side_min, side), max(side_max, side)
        overlap = (min(ax, bx) <= _FRONT and max(ax, bx) >= -_REAR and min(ay, by) <= _HALF
                   and max(ay, by) >= -_HALF and side_min <= 0.0 and side_max >= 0.0)
        best = min(best, 0.0 if overlap else dist)
    return best


@cached_njit("clearance")
def _end_to_box(qx, qy):
    return np.hypot(max(-_REAR - qx, qx - _FRONT, 0.0), max(abs(qy) - _HALF, 0.0))


def box_clearance(walls: Walls, pose: tuple[float, float, float]) -> float:
    """Smallest distance from the robot body at ``pose = (x, y, heading_rad)`` to any wall; 0.0
    where a wall overlaps it.

    For a segment clear of a convex polygon the nearest pair always includes a segment end or a
    polygon corner, so the distance is the smaller of end-to-box and corner-to-segment; overlap is
    found by separating axes (the robot's x and y axes and the wall's normal)."""
    x, y, th = pose
    return float(_box_clearance(walls.a, walls.e, x, y, th))


class MinClearance:
    """The smallest ``box_clearance`` over a sequence of poses, without measuring every pose.

    No body point moves further than ``|dp| + |dheading| * reach`` between two poses (``reach``:
    the farthest body point from the centre), and the clearance cannot fall by more than that. So
    a lower bound is carried from the last measurement, and a pose is measured only when that bound
    is no longer above the minimum so far: the minimum is exact, the cost mostly skipped."""

    def __init__(self, walls: Walls):
        self._walls = walls
        self._reach = math.hypot(max(_FRONT, _REAR), _HALF)
        self.minimum = math.inf
        self.measured = 0                 # poses measured exactly, for the benchmark
        self._bound = -math.inf
        self._last: tuple[float, float, float] | None = None

    def update(self, pose: tuple[float, float, float]) -> None:
        if self._last is not None:
            lx, ly, lth = self._last
            self._bound -= math.hypot(pose[0] - lx, pose[1] - ly) + abs(pose[2] - lth) * self._reach
        self._last = pose
        if self._bound <= self.minimum:
            self._bound = box_clearance(self._walls, pose)
            self.minimum = min(self.minimum, self._bound)
            self.measured += 1
