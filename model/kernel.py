"""One tick of the whole controller, shared by the float reference and the golden model.

`make_kernel(arith)` compiles (numba) a loop over ticks around the blocks of the hardware, in
the hardware's order. Everything discrete (receptor timing, activity detection,
self-organisation, the learning protocol, the motor latch) is this one code; only the
arithmetic of the synapses, membranes and TD learning comes from `arith` (float in
`model.reference`, fixed point in `model.golden`).

Tick semantics (the hardware's): every update of tick t reads the state at the start of t.
A receptor spike of tick t releases transmitter in tick t; a neuron spike of tick t reaches its
synapse terminals in tick t+1; membranes integrate the synaptic state at the start of the tick.
"""

from __future__ import annotations

import types

import numpy as np
from numba import njit

from . import topology as T
from .blocks import activity, learning, motor, receptors, selforg
from .frame import VETOED
from .jit import cached_njit, generated_module
from .state import N_LOG_FIELDS, kernel_entry_source  # noqa: F401 (N_LOG_FIELDS re-exported)

# the arithmetic `run` calls, by its global name there -> the field of `model.arith.arithmetic`
ARITH_NAMES = {"syn_step": "synapse_step", "mem_step": "membrane_step", "in_y": "input_from_y",
               "in_gate": "input_from_gate", "in_l5": "input_l5", "zero_input": "zero_input",
               "td_epoch": "td_epoch", "td_start": "td_start", "ase_init_value": "ase_init",
               "turn_cut": "turn_cut", "forward_cut": "forward_cut",
               "receptor_periods": "receptor_periods"}


def make_kernel(arith, name: str, constants_class: str, constants):
    """`run` compiled with the functions of ``arith`` (`ARITH_NAMES`) behind the entry of
    `model.state.kernel_entry_source` (state and constants as flat arrays, ``constants`` an
    instance of ``constants_class`` that gives the types), cached on disk as ``name``
    (`model.jit`). The arithmetic is bound as globals of a copy of `run`, not as a closure:
    numba cannot cache a closure over compiled functions (their pickles differ between
    processes), and it takes a function's globals as constants."""
    scope = {**globals(), **{k: getattr(arith, v) for k, v in ARITH_NAMES.items()}}
    module = generated_module(name, kernel_entry_source(constants_class, constants))
    module.run = njit(types.FunctionType(run.__code__, scope, "run"))
    return cached_njit(name)(module.entry)


def run(S, H, C, K, frame, n_ticks, moves_out, actives_out):  # noqa: F821 (ARITH_NAMES)
    """n_ticks ticks with one sensor frame (encoded); the movement after each in moves_out,
    the active neuron of each cluster in actives_out if it has rows."""
    record = actives_out.shape[0] > 0
    periods = receptor_periods(frame, C)
    sonar = int(frame[3])
    follow = int(frame[4])
    vetoed = int(frame[VETOED])   # the last command was not driven: concerns the first tick
    rsp = np.zeros(5, np.int64)
    spk = np.zeros(T.N_NEURONS, np.int64)
    # local views: hot loops must not go through the state tuple (reference counting)
    tx, ty, tu, t_live, t_src, t_cls = S.tx, S.ty, S.tu, S.t_live, S.t_src, S.t_cls
    nv, nref, n_live, n_in, n_cls, act = S.nv, S.nref, S.n_live, S.n_in, S.n_cls, S.act
    spk_out, ase, rec_phase, active = S.spk_out, S.ase, S.rec_phase, S.active
    tmask = np.zeros((T.N_L4, 3), np.bool_)
    for it in range(n_ticks):
        learning.transmit_mask(S, tmask)
        # -- receptors (Figs. 2, 4, 6, 11): one spike train each
        for r in range(5):
            rsp[r] = receptors.advance(rec_phase, r, periods[r], C)
        # -- LIF neurons (1)-(3) from the synaptic state at the start of the tick
        for n in range(T.N_NEURONS):
            spk[n] = 0
            if n_live[n] == 0:
                continue
            c = n_cls[n]
            if n >= T.L5_BASE:
                m = n - T.L5_BASE
                I = zero_input(C)
                for j in range(T.N_L4):
                    if tmask[j, m]:
                        I += in_l5(ty[T.T_L5 + j], ase[j, m], C)
            elif n >= T.L4_BASE[0]:
                I = in_y(ty[n_in[n, 0]], c, K, C) + in_gate(ty[n_in[n, 1]], C)
            else:
                I = in_y(ty[n_in[n, 0]], c, K, C)
                if n_in[n, 1] >= 0:
                    I += in_y(ty[n_in[n, 1]], c, K, C)
            v, fired = mem_step(nv[n], nref, n, I, c, K, C)
            nv[n] = v
            spk[n] = fired
            activity.update_trace(act, n, fired, C)
        # -- synapse terminals (4)-(7), driven by last tick's output spikes
        for k in range(T.N_TERMINALS):
            if t_live[k] == 0:
                continue
            src = t_src[k]
            sp = rsp[-1 - src] if src < 0 else spk_out[src]
            tx[k], ty[k], tu[k] = syn_step(tx[k], ty[k], tu[k], sp, t_cls[k], K)
        # -- activity detection, winner-take-all layer-4 output
        activity.find_active(active, n_live, act, C)
        for n in range(T.N_NEURONS):
            spk_out[n] = spk[n]
        activity.gate_layer4(spk_out, active, spk)
        # -- self-organisation of layers 2-4 (Secs. III-B to III-D)
        selforg.grow(S)
        # -- TD learning protocol (Sec. III-F) and layer 4 -> 5 growth (Sec. III-E)
        regime = receptors.turn_regime(frame, C)
        learning.step(S, H, C, frame, sonar, follow, regime, vetoed if it == 0 else 0,
                      td_epoch, td_start, forward_cut, turn_cut)
        selforg.connect_layer5(S, ase_init_value(C))
        # -- motor output: latch layer-5 spikes, the learning movement overrides
        moves_out[it] = motor.step(S, H, spk, C)
        if record:
            for c in range(T.N_CLUSTERS):
                actives_out[it, c] = active[c]
        S.clock[0] += 1
