"""TD learning arithmetic in float (10)-(14)."""

from numba import njit


@njit(inline="always")
def ase_init(C):
    return C.ase_init


@njit(inline="always")
def reward(m, frame, value, C):
    if m == 0:
        d = frame[1]
        return 1.0 if d >= C.front_far_m else C.forward_offset + d   # (12)
    return value / 7.0                                                # (13)


@njit(inline="always")
def start(S, j, m, frame, value, C):
    S.r_prev[j, m] = reward(m, frame, value, C)
    S.v_prev[j, m] = C.v0


@njit(inline="always")
def epoch(S, j, m, t, frame, value, C):
    r = reward(m, frame, value, C)
    v = C.v_coef[t - 1][0] * r + C.v_coef[t - 1][1] * S.r_prev[j, m]   # (14)
    delta = r + C.gamma * v - S.v_prev[j, m]                            # (10)
    a = S.ase[j, m] + C.eta * delta                                     # (11)
    S.ase[j, m] = min(max(a, 0.0), C.ase_max)
    S.r_prev[j, m] = r
    S.v_prev[j, m] = v
    return r, delta


@njit(inline="always")
def forward_cut(ase, C):
    return ase < C.ase_init


@njit(inline="always")
def turn_cut(a_left, a_right, C):
    if abs(a_left - a_right) < C.turn_small_difference:
        return 3
    return 1 if a_left < a_right else 2
