"""Self-organisation (Secs. III-B to III-E): neurons of layers 2-4 are grown the first time their
inputs are active together, and a layer-4 neuron is fully connected to layer 5 at its first
output spike.

The order in which a layer-4 neuron learns its three movements is fixed per neuron at reset
(`movement_orders`), so that it does not depend on the order in which neurons happen to connect:
by default forward, the turn away from the neuron's cluster's side, then the turn toward it;
or Sec. V's random order, drawn independently and uniformly for each neuron from the seed."""

from itertools import permutations

import numpy as np
from numba import njit

from .. import topology as T

# layer 5's movements as indices (T.L5_NAMES), and their six orders
FORWARD, LEFT, RIGHT = (T.L5_NAMES.index(m) for m in ("forward", "left", "right"))
PERMUTATIONS = tuple(permutations(range(len(T.L5_NAMES))))


@njit(inline="always")
def new_index(grown, count, side, code, capacity):
    """The index in its layer of the neuron grown for input combination ``code`` of ``side``,
    claimed now, the first time the combination is active while the layer has room; -1 when it
    was grown before or the layer is full. ``grown`` maps a combination to its index (-1: none),
    ``count`` holds the neurons grown so far."""
    if grown[side, code] >= 0 or count[side] >= capacity:
        return -1
    i = count[side]
    grown[side, code] = i
    count[side] = i + 1
    return i


@njit(inline="always")
def wire(S, n, in0, in1):
    """Neuron n made live, with terminals in0 and in1 as its inputs."""
    S.n_in[n, 0] = in0
    S.n_in[n, 1] = in1
    S.n_live[n] = 1


@njit(inline="always")
def grow(S):
    front = S.active[T.C_FRONT]
    orient = S.active[T.C_ORIENT]
    for side in range(2):
        # Layer 2: a new neuron the first time a front / side pair is active together
        sd = S.active[T.C_LEFT + side]
        if front >= 0 and sd >= 0:
            pair = (front - T.FRONT_NEURONS[0]) * 3 + (sd - T.SIDE_NEURONS[side][0])
            i = new_index(S.map2, S.cnt2, side, pair, T.N_L2)
            if i >= 0:
                wire(S, T.L2_BASE[side] + i, T.T_L2 + (front - T.FRONT_NEURONS[0]),
                     T.T_L2 + 2 + side * 3 + (sd - T.SIDE_NEURONS[side][0]))
                S.t_live[T.T_L3_L2 + side * T.N_L2 + i] = 1
        # Layer 3: a new neuron the first time an orientation neuron and an L2 neuron are
        # active together; its layer-4 neighbour and the decision gate come with it
        l2 = S.active[T.C_L2[side]]
        if orient >= 0 and l2 >= 0:
            j = l2 - T.L2_BASE[side]
            code = (orient - T.ORIENT_NEURONS[0]) * T.N_L2 + j
            i = new_index(S.map3, S.cnt3, side, code, T.N_L3)
            if i >= 0:
                wire(S, T.L3_BASE[side] + i, T.T_L3_ORIENT + (orient - T.ORIENT_NEURONS[0]),
                     T.T_L3_L2 + side * T.N_L2 + j)
                S.t_live[T.T_L4 + side * T.N_L3 + i] = 1
                wire(S, T.L4_BASE[side] + i, T.T_L4 + side * T.N_L3 + i, T.T_GATE + side)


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



def movement_orders(seed: int, *, away_first: bool) -> list[int]:
    """The index into `PERMUTATIONS` of each layer-4 neuron (the left cluster's, then the
    right's; LearningParams.away_first): forward, away, toward for every neuron, or each drawn
    uniformly from numpy's PCG64 generator seeded with ``seed``, independently of the other
    neurons (the RTLs hold the same list as a ROM)."""
    if away_first:
        # following left, the turn away is right
        per_side = [PERMUTATIONS.index((FORWARD, RIGHT, LEFT)),
                    PERMUTATIONS.index((FORWARD, LEFT, RIGHT))]
        return [per_side[j // T.N_L3] for j in range(T.N_L4)]
    return [int(k) for k in np.random.default_rng(seed).integers(len(PERMUTATIONS), size=T.N_L4)]
