"""Wall segments and vectorised ray casting against them, in numpy.

Every physics step the sensors ask how far each of their rays travels before it meets a wall.
``cast_rays`` answers for all rays against all segments in a handful of array operations, not one
query per beam. Walls are line segments of zero thickness; a thick wall is written as its outline.
"""

from __future__ import annotations

import math

import numpy as np

from model.jit import cached_njit

__all__ = ["Walls", "cast_rays", "segment_distance", "sector_distance"]


@cached_njit("geometry")
def segment_distance(ax, ay, ex, ey, px, py):
    """Distance from the point (px, py) to the segment from (ax, ay) along (ex, ey) (of positive
    length, as `Walls` holds them), compiled."""
    u = min(max(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    return math.hypot(ax + u * ex - px, ay + u * ey - py)


class Walls:
    """Wall segments as arrays: start points ``a`` and edge vectors ``e`` (end minus start), (S, 2).

    Parameters
    ----------
    segments : array-like of shape (S, 4)
        Rows ``x1, y1, x2, y2`` in metres; every segment must have a positive length."""

    def __init__(self, segments):
        seg = np.array(segments, dtype=float)
        if seg.ndim != 2 or seg.shape[1] != 4 or len(seg) == 0:
            raise ValueError(f"wall segments must be a non-empty (S, 4) array, "
                             f"not shape {seg.shape}")
        if not np.all(np.isfinite(seg)):
            raise ValueError("wall segment coordinates must be finite numbers")
        a, e = seg[:, :2], seg[:, 2:] - seg[:, :2]
        short = np.flatnonzero(np.hypot(e[:, 0], e[:, 1]) == 0.0)
        if short.size:
            raise ValueError(f"wall segment {int(short[0])} has zero length: "
                             f"{seg[short[0]].tolist()}")
        self.segments, self.a, self.e = seg, a, e
        # Ray-casting terms that depend on the walls only (see cast_rays).
        self._n_e = np.column_stack([e[:, 1], -e[:, 0]])      # (S, 2): p . n_e = cross(p, e)
        self._n_a = np.column_stack([-a[:, 1], a[:, 0]])      # (S, 2): p . n_a = cross(a, p)
        self._a_x_e = (a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0])[:, None]   # (S, 1): cross(a, e)
        for arr in (self.segments, self.a, self.e, self._n_e, self._n_a, self._a_x_e):
            arr.setflags(write=False)

    def __len__(self) -> int:
        return len(self.segments)


def cast_rays(walls: Walls, origins: np.ndarray, directions: np.ndarray,
              max_range: float | np.ndarray) -> np.ndarray:
    """Distance along each ray to the first wall it meets, capped at ``max_range`` (a number, or
    one per ray), which is also what a ray that meets no wall reads.

    ``origins`` is (R, 2) or (1, 2) (one origin for every ray), ``directions`` (R, 2) unit vectors.
    Solving ``o + t d = a + u e`` gives ``t = cross(a - o, e) / cross(d, e)`` and
    ``u = cross(a - o, d) / cross(d, e)``; a ray-segment pair is a hit when ``t >= 0`` and
    ``0 <= u <= 1`` (a ray parallel to a wall never hits it). The cross products are expanded into
    matrix products so that all S x R pairs come out of three ``@``; the arrays are laid out
    (S, R) because numpy reduces quickly over the first axis and slowly over a short last one."""
    o, d = origins.T, directions.T                                    # (2, R)
    den = walls._n_e @ d                                              # cross(d, e)
    t_num = walls._a_x_e - walls._n_e @ o                             # cross(a, e) - cross(o, e)
    u_num = walls._n_a @ d + (o[1] * d[0] - o[0] * d[1])              # cross(a, d) - cross(o, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = t_num / den
        u = u_num / den
    miss = np.abs(u - 0.5) > 0.5
    miss |= t < 0.0
    miss |= np.isnan(u)
    t[miss] = np.inf
    return np.minimum(t.min(axis=0), max_range)


def _cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]


def sector_distance(walls: Walls, origins: np.ndarray, first: np.ndarray,
                    width: float) -> np.ndarray:
    """Distance from each origin to the nearest wall point whose bearing from it lies in the
    sector from ``first`` counterclockwise through ``width`` (radians, 0 < width < pi); inf where
    no wall point does. ``origins`` is (N, 2), ``first`` (N,).

    The nearest such point is never hidden (a wall in front of it would be nearer and in the
    sector), so this is the minimum a noise-free scan of the sector reads. A convex sector cuts
    each segment in one interval, and along it the distance grows away from the segment's nearest
    point: it is least at that point if the sector holds it, otherwise at the interval's end on
    its side, where one of the sector's two edges crosses the segment."""
    if not 0.0 < width < math.pi:
        raise ValueError(f"width must be in (0, pi) radians, not {width!r}")
    o = np.asarray(origins, dtype=float)[:, None, :]                     # (N, 1, 2)
    first = np.asarray(first, dtype=float)[:, None]                      # (N, 1)
    edges = [np.stack([np.cos(b), np.sin(b)], axis=-1) for b in (first, first + width)]
    a, e = walls.a[None], walls.e[None]                                   # (1, S, 2)

    def inside(v):
        return (_cross(edges[0], v) >= 0.0) & (_cross(v, edges[1]) >= 0.0)

    u = np.clip(np.sum((o - a) * e, axis=-1) / np.sum(e * e, axis=-1), 0.0, 1.0)
    v = a + u[..., None] * e - o                                          # to the nearest point
    best = np.where(inside(v), np.hypot(v[..., 0], v[..., 1]), np.inf)
    for d in edges:                                                       # the sector's edges
        den = _cross(d, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = _cross(a - o, e) / den
            s = _cross(a - o, d) / den
        best = np.minimum(best, np.where((t >= 0.0) & (s >= 0.0) & (s <= 1.0), t, np.inf))
    return best.min(axis=1)
