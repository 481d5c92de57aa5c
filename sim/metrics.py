"""Wall-following measures of a run (see pioneer3dx.md, "metrics in use elsewhere").

The distance to the wall is the laser region minimum on the follow side (dright when following
on the right, dleft on the left; clamped at 2 m), as the robot sensed it, noise included: the
quantity the paper plots in Figs. 22 and 25. The target band is 0.8-1.2 m (ibid.).
"""

from __future__ import annotations

import numpy as np

from model.frame import D_MAX_M, Move

__all__ = ["BAND_M", "LAST_WINDOW_S", "in_band", "in_band_fraction", "out_of_band_fractions",
           "path_length", "STALL_RADIUS_M", "STALL_S", "stays", "longest_stay", "is_stall",
           "move_fractions", "region_visit"]

BAND_M = (0.8, 1.2)     # Figs. 22 and 25
LAST_WINDOW_S = 500.0   # "During the final 500 s, the robot did not stray outside" (Sec. V)
# A stall: the robot's centre stays within STALL_RADIUS_M of one point for STALL_S or more. A
# robot turning left and right in place in a corner can stay in the band without following any
# wall; the controller's own manoeuvres in place (a 180-degree turn takes 31 s at 0.1 rad/s,
# a neuron's three learning movements 36 s) stay shorter.
STALL_RADIUS_M = 0.3
STALL_S = 120.0


def in_band(distance_m: np.ndarray, *, band: tuple[float, float] = BAND_M) -> np.ndarray:
    """Per sample: ``band[0] <= distance <= band[1]``."""
    d = np.asarray(distance_m, dtype=float)
    return (d >= band[0]) & (d <= band[1])


def in_band_fraction(distance_m: np.ndarray, *, band: tuple[float, float] = BAND_M) -> float:
    """Fraction of samples `in_band`; NaN for no samples."""
    d = np.asarray(distance_m, dtype=float)
    if d.size == 0:
        return float("nan")
    return float(np.mean(in_band(d, band=band)))


def out_of_band_fractions(distance_m: np.ndarray, *, band: tuple[float, float] = BAND_M
                          ) -> dict[str, float]:
    """Where the samples outside the band lie, as fractions of all samples: "near" (below it),
    "far" (above it, a wall sensed) and "lost" (at the 2-m clamp: no wall in the follow-side
    region, as when the robot turns round a wall's end and the end falls behind the laser's
    -90/+90 degree field); NaN each for no samples."""
    d = np.asarray(distance_m, dtype=float)
    if d.size == 0:
        return {"near": float("nan"), "far": float("nan"), "lost": float("nan")}
    return {"near": float(np.mean(d < band[0])),
            "far": float(np.mean((d > band[1]) & (d < D_MAX_M))),
            "lost": float(np.mean(d >= D_MAX_M))}


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    """Length of the polyline through the points (m)."""
    return float(np.hypot(np.diff(x), np.diff(y)).sum())


def stays(t: np.ndarray, x: np.ndarray, y: np.ndarray, *,
          radius: float = STALL_RADIUS_M) -> list[tuple[float, float]]:
    """The stretches (first and last time, s) in which the points stay within ``radius`` of the
    stretch's first point, taken one after another (each begins where the last one left its
    circle)."""
    t, x, y = (np.asarray(a, dtype=float) for a in (t, x, y))
    found, i, n = [], 0, t.size
    while i < n:
        away = np.flatnonzero(np.hypot(x[i:] - x[i], y[i:] - y[i]) > radius)
        j = i + (int(away[0]) if away.size else n - i)   # the first point outside, or the end
        found.append((float(t[i]), float(t[j - 1])))
        i = j
    return found


def longest_stay(t: np.ndarray, x: np.ndarray, y: np.ndarray, *,
                 radius: float = STALL_RADIUS_M) -> float:
    """The longest of the `stays` (s); 0.0 for fewer than two points."""
    return max((b - a for a, b in stays(t, x, y, radius=radius)), default=0.0)


def is_stall(longest_stay_s: float | None) -> bool:
    """A `longest_stay` of `STALL_S` or more; None (not measured) is none."""
    return longest_stay_s is not None and longest_stay_s >= STALL_S


def move_fractions(moves: np.ndarray) -> dict[str, float]:
    """Share of steps spent on each motor command that occurs, by ``Move.label``."""
    codes, counts = np.unique(np.asarray(moves), return_counts=True)
    total = counts.sum()
    return {Move(int(c)).label: float(n / total) for c, n in zip(codes, counts)}


def region_visit(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                 box: tuple[float, float, float, float]) -> dict:
    """Did the robot's centre enter the box, and leave it again afterwards (an escape)? With
    every visit as [entered s, left s], left None for a visit the run's end cuts short, so that
    a robot inside at the end can be told from one that is stuck there."""
    t = np.asarray(t, dtype=float)
    inside = (x >= box[0]) & (x <= box[2]) & (y >= box[1]) & (y <= box[3])
    if not inside.any():
        return {"entered": False, "escaped": False, "entered_at_step": None, "visits_s": []}
    first = int(np.argmax(inside))
    edges = np.flatnonzero(np.diff(inside.astype(np.int8))) + 1   # first sample of each change
    starts = ([0] if inside[0] else []) + [int(i) for i in edges if inside[i]]
    ends = [int(i) for i in edges if not inside[i]]
    visits = [[float(t[a]), float(t[ends[k]]) if k < len(ends) else None]
              for k, a in enumerate(starts)]
    return {"entered": True, "escaped": bool((~inside[first:]).any()), "entered_at_step": first,
            "visits_s": visits}
