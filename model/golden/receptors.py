"""Receptor periods in fixed point: time in 1/50 ms phase units, so the ISI of (15) for a
distance of d mm is exactly at_zero + d units (8000 + d by default: 160 ms + d/50 ms) and no
division is needed; the spike timing itself is `model.blocks.receptors.advance` (one tick =
50 units)."""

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
