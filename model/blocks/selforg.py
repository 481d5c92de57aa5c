"""Self-organisation (Secs. III-B to III-E): neurons of layers 2-4 are grown the first time their
inputs are active together, and a layer-4 neuron is fully connected to layer 5 at its first
output spike.

The random order in which a layer-4 neuron learns its three movements is drawn per neuron at
reset (`movement_orders`), from a seeded 16-bit LFSR, so that it does not depend on the order in
which neurons happen to connect."""

from numba import njit

from .. import topology as T


@njit(inline="always")
def grow(S):
    front = S.active[T.C_FRONT]
    orient = S.active[T.C_ORIENT]
    for side in range(2):
        # Layer 2: a new neuron the first time a front / side pair is active together
        sd = S.active[T.C_LEFT + side]
        if front >= 0 and sd >= 0:
            pair = (front - T.FRONT_NEURONS[0]) * 3 + (sd - T.SIDE_NEURONS[side][0])
            if S.map2[side, pair] < 0 and S.cnt2[side] < T.N_L2:
                i = S.cnt2[side]
                S.map2[side, pair] = i
                S.cnt2[side] = i + 1
                n = T.L2_BASE[side] + i
                S.n_in[n, 0] = T.T_L2 + (front - T.FRONT_NEURONS[0])
                S.n_in[n, 1] = T.T_L2 + 2 + side * 3 + (sd - T.SIDE_NEURONS[side][0])
                S.n_live[n] = 1
                S.t_live[T.T_L3_L2 + side * T.N_L2 + i] = 1
        # Layer 3: a new neuron the first time an orientation neuron and an L2 neuron are
        # active together; its layer-4 neighbour and the decision gate come with it
        l2 = S.active[T.C_L2[side]]
        if orient >= 0 and l2 >= 0:
            j = l2 - T.L2_BASE[side]
            code = (orient - T.ORIENT_NEURONS[0]) * T.N_L2 + j
            if S.map3[side, code] < 0 and S.cnt3[side] < T.N_L3:
                i = S.cnt3[side]
                S.map3[side, code] = i
                S.cnt3[side] = i + 1
                n3 = T.L3_BASE[side] + i
                S.n_in[n3, 0] = T.T_L3_ORIENT + (orient - T.ORIENT_NEURONS[0])
                S.n_in[n3, 1] = T.T_L3_L2 + side * T.N_L2 + j
                S.n_live[n3] = 1
                S.t_live[T.T_L4 + side * T.N_L3 + i] = 1
                n4 = T.L4_BASE[side] + i
                S.n_in[n4, 0] = T.T_L4 + side * T.N_L3 + i
                S.n_in[n4, 1] = T.T_GATE + side
                S.n_live[n4] = 1


@njit(inline="always")
def connect_layer5(S, ase0):
    for j in range(T.N_L4):
        n = T.L4_BASE[0] + j
        if S.spk_out[n] and S.l5_conn[j] == 0:
            S.l5_conn[j] = 1
            S.t_live[T.T_L5 + j] = 1
            for m in range(3):
                S.ase[j, m] = ase0
                S.epoch[j, m] = 0
                S.cut[j, m] = 0



def lfsr_step(s: int) -> int:
    """16-bit Galois LFSR, taps 0xB400 (maximal length)."""
    return (s >> 1) ^ (0xB400 if s & 1 else 0)


def movement_orders(seed: int, n: int) -> list[int]:
    """Index into learning.PERMUTATIONS for each of n layer-4 neurons: the LFSR, started at
    seed mod 65535 + 1, advanced once per neuron, mapped to 0-5 by (state * 6) >> 16."""
    s, out = seed % 65535 + 1, []
    for _ in range(n):
        s = lfsr_step(s)
        out.append((s * 6) >> 16)
    return out
