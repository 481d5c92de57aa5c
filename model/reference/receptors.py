"""Receptor periods in float: (15) ISI = 20 d + 160 ms, (8) orientation, Fig. 11 decision; the
spike timing itself is `model.blocks.receptors.advance` (one tick = 1 ms)."""

import numpy as np
from numba import njit

from ..blocks.receptors import orientation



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
