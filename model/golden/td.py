"""TD learning arithmetic, fixed point (10)-(14): rewards, V, delta, ASE (SQ4.16 / UQ8.16)."""

from numba import njit

from ..fixed import TD_ONE


@njit(inline="always")
def mulc(v, k, s):
    return (v * k + (1 << (s - 1))) >> s


@njit(inline="always")
def ase_init(C):
    return C.ase_init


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
    S.r_prev[j, m] = reward(m, frame, value, C)
    S.v_prev[j, m] = C.v0


@njit(inline="always")
def epoch(S, j, m, t, frame, value, C):
    """End of second t = 1..3: V(St) by (14), delta by (10), ASE by (11)."""
    r = reward(m, frame, value, C)
    v = C.v_coef[t - 1][0] * r + C.v_coef[t - 1][1] * S.r_prev[j, m]
    delta = r + mulc(v, C.k_gamma, C.s_gamma) - S.v_prev[j, m]
    a = S.ase[j, m] + mulc(delta, C.k_eta, C.s_eta)
    if a < 0:
        a = 0
    if a > C.ase_max:
        a = C.ase_max
    S.ase[j, m] = a
    S.r_prev[j, m] = r
    S.v_prev[j, m] = v
    return r, delta


@njit(inline="always")
def forward_cut(ase, C):
    return ase < C.ase_init


@njit(inline="always")
def turn_cut(a_left, a_right, C):
    d = a_left - a_right
    if d < 0:
        d = -d
    if d < C.turn_small_difference:
        return 3
    return 1 if a_left < a_right else 2
