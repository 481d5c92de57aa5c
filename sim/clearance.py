"""How close the robot's body comes to the walls: the exact distance, and its minimum over a run.

The body is the rectangle of ``sim.pioneer`` (x in [-rear, front], y in [-half_width, half_width]
in the robot frame). ``box_clearance`` is the exact distance from it to the nearest wall;
``MinClearance`` keeps the smallest value over a run, measuring only when the robot may have come
closer than ever before.
"""

from __future__ import annotations

import math

import numpy as np

from sim import pioneer
from sim.geometry import Walls

__all__ = ["box_clearance", "MinClearance"]

_FRONT, _REAR, _HALF = pioneer.BODY_FRONT_M, pioneer.BODY_REAR_M, pioneer.BODY_WIDTH_M / 2
_CORNERS = np.array([[-_REAR, -_HALF], [_FRONT, -_HALF], [_FRONT, _HALF], [-_REAR, _HALF]])


def box_clearance(walls: Walls, pose: tuple[float, float, float]) -> float:
    """Smallest distance from the robot body at ``pose = (x, y, heading_rad)`` to any wall; 0.0
    where a wall overlaps it.

    For a segment clear of a convex polygon the nearest pair always includes a segment end or a
    polygon corner, so the distance is the smaller of end-to-box and corner-to-segment; overlap is
    found by separating axes (the robot's x and y axes and the wall's normal)."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    px, py = walls.a[:, 0] - x, walls.a[:, 1] - y                     # wall ends in the robot frame
    ax, ay = c * px + s * py, -s * px + c * py
    ex, ey = c * walls.e[:, 0] + s * walls.e[:, 1], -s * walls.e[:, 0] + c * walls.e[:, 1]
    bx, by = ax + ex, ay + ey

    def end_to_box(qx, qy):
        gx = np.maximum(np.maximum(-_REAR - qx, qx - _FRONT), 0.0)
        gy = np.maximum(np.abs(qy) - _HALF, 0.0)
        return np.hypot(gx, gy)

    cx, cy = _CORNERS[:, 0:1], _CORNERS[:, 1:2]                        # (4, 1)
    u = np.clip(((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)   # (4, S)
    corner_to_wall = np.hypot(ax + u * ex - cx, ay + u * ey - cy).min(axis=0)
    dist = np.minimum(np.minimum(end_to_box(ax, ay), end_to_box(bx, by)), corner_to_wall)

    side = (cx - ax) * ey - (cy - ay) * ex                         # corners against the wall line
    overlap = ((np.minimum(ax, bx) <= _FRONT) & (np.maximum(ax, bx) >= -_REAR)
               & (np.minimum(ay, by) <= _HALF) & (np.maximum(ay, by) >= -_HALF)
               & (side.min(axis=0) <= 0.0) & (side.max(axis=0) >= 0.0))
    return float(np.where(overlap, 0.0, dist).min())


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
