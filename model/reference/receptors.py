"""Receptors in float: (15) ISI = 20 d + 160 ms, (8) orientation, Fig. 11 decision; a
receptor spikes at the first tick at which the time since its last spike reaches the ISI."""

import numpy as np
from numba import njit

from ..blocks.receptors import orientation

EPS_MS = 1e-9   # the phase accumulates float rounding; a period reached within it has elapsed


@njit(inline="always")
def periods(frame, C):
    """frame: float64 [d_left_m, d_front_m, d_right_m, sonar, follow], distances <= 2 m."""
    p = np.empty(5, np.float64)
    p[0] = C.isi_at_zero + C.isi_per_m * frame[1]
    p[1] = C.isi_at_zero + C.isi_per_m * frame[0]
    p[2] = C.isi_at_zero + C.isi_per_m * frame[2]
    p[3] = C.orient_isi[orientation(int(frame[3]), int(frame[4]))]
    p[4] = C.decision_isi[int(frame[4])]
    return p


@njit(inline="always")
def advance(phase, r, period, C):
    ph = phase[r] + 1.0
    spike = 0
    if ph >= period - EPS_MS:
        spike = 1
        ph -= period
        if ph >= period:
            ph = 0.0
    phase[r] = ph
    return spike


@njit(inline="always")
def turn_regime(frame, C):
    d = frame[0] if frame[4] == 0 else frame[2]
    if frame[1] < d:
        d = frame[1]
    if d < C.turn_near_m:
        return -1
    if d > C.turn_far_m:
        return 1
    return 0
