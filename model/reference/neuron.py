"""LIF neuron in float and physical units: tau du/dt = -u + R_in I_tot (1), I = y ASE (3);
u in mV, R_in in MOhm, ASE in nA (MOhm x nA = mV)."""

from numba import njit


@njit(inline="always")
def zero_input(C):
    return 0.0


@njit(inline="always")
def input_from_y(y, c, K, C):
    return C.r_in * K[c, 5] * y


@njit(inline="always")
def input_from_gate(y, C):
    return C.r_in * C.ase_gate * y


@njit(inline="always")
def input_l5(y, ase, C):
    return C.r_in * ase * y


@njit(inline="always")
def step(v, nref, n, I, c, K, C):
    if nref[n] > 0:
        nref[n] -= 1
        return C.reset, 0
    v = v + (I - v) / C.tau_mem
    if v >= C.threshold:
        nref[n] = C.refractory
        return C.reset, 1
    return v, 0
