"""TD learning arithmetic, fixed point (10)-(14): rewards, V, delta, ASE (SQ4.16 / UQ8.16).

What the float reference does alike (the value (14), the kept state, the cuts) is in
`model.td_steps`."""

from numba import njit

from .. import td_steps
from ..fixed import TD_ONE
from ..td_steps import ase_init, forward_cut, turn_cut  # noqa: F401 (this arithmetic's td)


@njit(inline="always")
def mulc(v, k, s):
    return (v * k + (1 << (s - 1))) >> s


@njit(inline="always")
def reward(m, frame, value, C):
    if m == 0:   # (12): full reward when the front is far, else 0.1 + dfront
        d = frame[1]
        if d >= C.front_far_mm:
            return TD_ONE
        return mulc(C.forward_offset_mm + d, C.k_per_mm, C.s_per_mm)
    return mulc(value, C.k_seventh, C.s_seventh)   # (13): s_min / 7


@njit(inline="always")
def start(S, j, m, frame, value, C):
    """Before the first second of a movement: r(S0) and V(S0) = 1.98 (14)."""
    td_steps.begin(S, j, m, reward(m, frame, value, C), C)


@njit(inline="always")
def epoch(S, j, m, t, frame, value, C):
    """End of second t = 1..3: V(St) by (14), delta by (10), ASE by (11) clamped to
    0..C.ase_max."""
    r = reward(m, frame, value, C)
    v = td_steps.value(S, j, m, t, r, C)
    delta = r + mulc(v, C.k_gamma, C.s_gamma) - S.v_prev[j, m]
    a = S.ase[j, m] + mulc(delta, C.k_eta, C.s_eta)
    if a < 0:
        a = 0
    if a > C.ase_max:
        a = C.ase_max
    td_steps.keep(S, j, m, r, v, a)
    return r, delta
