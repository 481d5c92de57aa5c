"""Grow a controller's network completely (every layer 2-4 neuron, every layer 4 -> 5
connection) by presenting each combination of active neurons to the real self-organisation
blocks: the worst case for benchmarks and cycle counts."""

from __future__ import annotations

from . import topology as T
from .blocks import selforg
from .controller import Controller


def grow_fully(ctrl: Controller) -> Controller:
    S = ctrl.state
    saved_active = S.active.copy()
    for f in range(2):
        for s in range(3):
            S.active[:] = -1
            S.active[T.C_FRONT] = T.FRONT_NEURONS[f]
            S.active[T.C_LEFT] = T.SIDE_NEURONS[0][s]
            S.active[T.C_RIGHT] = T.SIDE_NEURONS[1][s]
            selforg.grow(S)
    for o in range(3):
        for j in range(T.N_L2):
            S.active[:] = -1
            S.active[T.C_ORIENT] = T.ORIENT_NEURONS[o]
            S.active[T.C_L2[0]] = T.L2_BASE[0] + j
            S.active[T.C_L2[1]] = T.L2_BASE[1] + j
            selforg.grow(S)
    saved_spikes = S.spk_out.copy()
    S.spk_out[T.L4_BASE[0]:T.L5_BASE] = 1
    selforg.connect_layer5(S, ctrl.consts.ase_init)
    S.spk_out[:] = saved_spikes
    S.active[:] = saved_active
    return ctrl
