"""LIF neuron update, fixed point (1)-(3), membrane UQ7.30 normalised by R_in x ASE.

u <- u + (I - u) / tau_mem, saturating; a neuron in its refractory period is held at reset;
at or above threshold it spikes, resets and becomes refractory."""

from numba import njit

from ..fixed import L5_PRODUCT_SHIFT, MEM_MAX, Y_TO_MEM


@njit(inline="always")
def mulc(v, k, s):
    return (v * k + (1 << (s - 1))) >> s


@njit(inline="always")
def zero_input(C):
    return 0


@njit(inline="always")
def input_from_y(y, c, K, C):
    """A synapse of the neuron's own class: y in units of R ASE."""
    return y << Y_TO_MEM


@njit(inline="always")
def input_from_gate(y, C):
    """The decision gate into a layer-4 neuron, scaled by ASE_gate / ASE_layer4."""
    return mulc(y << Y_TO_MEM, C.k_gate, C.s_gate)


@njit(inline="always")
def input_l5(y, ase, C):
    """A layer 4 -> layer 5 connection: y ASE (UQ0.26 x UQ8.16) in units of R x 1 nA."""
    return (y * ase + (1 << (L5_PRODUCT_SHIFT - 1))) >> L5_PRODUCT_SHIFT


@njit(inline="always")
def step(v, nref, n, I, c, K, C):
    if nref[n] > 0:
        nref[n] -= 1
        return K[c, 9], 0
    v = v + mulc(I - v, C.k_leak, C.s_leak)        # (1), Euler, dt = 1 ms
    if v > MEM_MAX:
        v = MEM_MAX
    if v >= K[c, 8]:
        nref[n] = C.refractory
        return K[c, 9], 1
    return v, 0
