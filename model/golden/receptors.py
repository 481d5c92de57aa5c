"""Receptors in fixed point: time in 1/50 ms phase units, so the ISI of (15) for a distance of
d mm is exactly 8000 + d units (160 ms + d/50 ms) and no division is needed.

Each receptor adds phase_step (one tick = 50 units) to its phase; it spikes when the phase
reaches the period and subtracts the period (a period that shrank below the phase restarts it)."""

import numpy as np
from numba import njit

from ..blocks.receptors import orientation


@njit(inline="always")
def periods(frame, C):
    """frame: int64 [d_left_mm, d_front_mm, d_right_mm, sonar, follow], distances <= 2000."""
    p = np.empty(5, np.int64)
    p[0] = C.phase_at_zero + C.phase_per_mm * frame[1]   # front
    p[1] = C.phase_at_zero + C.phase_per_mm * frame[0]   # left
    p[2] = C.phase_at_zero + C.phase_per_mm * frame[2]   # right
    p[3] = C.orient_phase[orientation(frame[3], frame[4])]
    p[4] = C.decision_phase[frame[4]]
    return p


@njit(inline="always")
def advance(phase, r, period, C):
    ph = phase[r] + C.phase_step
    spike = 0
    if ph >= period:
        spike = 1
        ph -= period
        if ph >= period:
            ph = 0
    phase[r] = ph
    return spike


@njit(inline="always")
def turn_regime(frame, C):
    """Distance regime of the turn reward: min(d_side, d_front) against 0.9 / 1.1 m."""
    d = frame[0] if frame[4] == 0 else frame[2]
    if frame[1] < d:
        d = frame[1]
    if d < C.turn_near_mm:
        return -1
    if d > C.turn_far_mm:
        return 1
    return 0
