"""Motor output (Sec. III-E): layer-5 spikes become the latched movement.

The first layer-5 spike opens a window of C.motor_window ticks; the neurons that spike in it
(forward, left, right -> bits 0, 1, 2) are latched when it closes and kept (the CPG remark of
Sec. III-F) until the next window. While a learning movement runs it is the command."""

from numba import njit

from .. import topology as T


@njit(inline="always")
def step(S, spk, C):
    fired = spk[T.L5_BASE] | (spk[T.L5_BASE + 1] << 1) | (spk[T.L5_BASE + 2] << 2)
    if S.motor[1] == 0:
        if fired:
            S.motor[1] = C.motor_window
            S.motor[2] = fired
    else:
        S.motor[2] |= fired
    if S.motor[1] > 0:
        S.motor[1] -= 1
        if S.motor[1] == 0:
            S.motor[0] = S.motor[2]
    if S.ep[0]:
        return 1 << S.ep[2]
    return S.motor[0]
