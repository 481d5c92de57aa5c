"""Motor output (Sec. III-E): layer-5 spikes become the latched movement.

The first layer-5 spike opens a window of C.motor_window ticks; the neurons that spike in it
(forward, left, right -> bits 0, 1, 2) are latched when it closes and kept (the CPG remark of
Sec. III-F) until the next window. While a learning movement runs it is the command.

C.persist_l1 (MotorParams.persist_until_layer1_change), Sec. III-F as written: "Movement begins
at the firing of a layer 5 neuron(s) and that movement continues until the robot senses a change
in the environment that will cause a change in the active layer 1 neurons. Additional spikes from
layer 5 neurons are not required for repeated movement to continue". A movement latched (by a
window, or by the start of a learning movement) records the active layer-1 neurons (H[PERSIST_L1:
PERSIST_L1 + 4]) and is armed (H[PERSIST_ARMED]); while it is armed no window opens, so layer-5
spikes do not replace it; once any active layer-1 neuron differs from the recorded ones it is
disarmed, and the next window sets the movement. C.stop_l1 (stop_at_layer1_change): the
movement also ends there (NONE until that window), "continues until" read as "ends at"."""

from numba import njit

from .. import topology as T
from ..state import EP_MOVEMENT, EP_RUNNING

PERSIST_ARMED, PERSIST_L1 = 7, 8   # H[7], H[8:12] (model.state.new_hold, only when on)


@njit(inline="always")
def arm(S, H):
    """C.persist_l1: the movement just latched persists until layer 1 changes from now."""
    H[PERSIST_ARMED] = 1
    for i in range(4):
        H[PERSIST_L1 + i] = S.active[T.L1_CLUSTERS[i]]


@njit(inline="always")
def step(S, H, spk, C):
    fired = spk[T.L5_BASE] | (spk[T.L5_BASE + 1] << 1) | (spk[T.L5_BASE + 2] << 2)
    if C.persist_l1 and H[PERSIST_ARMED]:
        for i in range(4):
            if S.active[T.L1_CLUSTERS[i]] != H[PERSIST_L1 + i]:
                H[PERSIST_ARMED] = 0
        if H[PERSIST_ARMED]:
            fired = 0                 # the movement persists: layer-5 spikes open no window
        elif C.stop_l1:
            S.motor[0] = 0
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
            if C.persist_l1:
                arm(S, H)
    if S.ep[EP_RUNNING]:
        return 1 << S.ep[EP_MOVEMENT]
    return S.motor[0]
