"""TD learning arithmetic in float (10)-(14); what the golden model does alike (the value (14),
the kept state, the cuts) is in `model.td_steps`."""

from numba import njit

from .. import td_steps
from ..td_steps import ase_init, forward_cut, turn_cut  # noqa: F401 (this arithmetic's td)


@njit(inline="always")
def reward(m, frame, value, C):
    if m == 0:
        d = frame[1]
        return 1.0 if d >= C.front_far_m else C.forward_offset + d   # (12)
    return value / 7.0                                                # (13)


@njit(inline="always")
def start(S, j, m, frame, value, C):
    td_steps.begin(S, j, m, reward(m, frame, value, C), C)


@njit(inline="always")
def epoch(S, j, m, t, frame, value, C):
    r = reward(m, frame, value, C)
    v = td_steps.value(S, j, m, t, r, C)                                # (14)
    delta = r + C.gamma * v - S.v_prev[j, m]                            # (10)
    a = S.ase[j, m] + C.eta * delta                                     # (11)
    td_steps.keep(S, j, m, r, v, min(max(a, 0.0), C.ase_max))
    return r, delta
