"""Fixed-point formats of the golden model, derived from the float parameters.

This is the bit-level contract shared by the golden model and the hardware generator: every
width and integer constant below is computed from `model.params`, never typed.

Formats (RFC 41 notation, UQ = unsigned, SQ = signed two's complement):
  synapse x            UQ1.26   (x = 1.0 at rest is representable)
  synapse y, U1        UQ0.26
  membrane u           UQ7.30   in units of R_in * ASE of the neuron's class (see below)
  ASE (layer 5)        UQ8.16   nA
  reward r, V, delta   SQ4.16
  activity trace       UQ16.0
  distances            integer mm, 0-2000

Membranes are normalised: for a neuron whose inputs share one class, (1) reads
tau du/dt = -u + R ASE y, so u / (R ASE) obeys tau du'/dt = -u' + y; its threshold becomes
threshold / (R ASE). A layer-4 neuron is normalised by its layer-3 input's ASE (the decision gate
input is scaled by the ratio of the two ASEs); a layer-5 neuron by R x 1 nA, its inputs y ASE.

Multiplication by a constant c is `mulc(v, k, s) = (v * k + 2^(s-1)) >> s` (round half up,
arithmetic shift) with k = round(c 2^s) holding CONST_BITS significant bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frame import D_MAX_M
from .params import ControllerParams, DEFAULT
from .topology import N_L4

# Widths measured, not guessed: with 24-bit synapse state the two models' spike trains part
# after ~8 s of varied input (a near-threshold layer-1 neuron) and the motor commands agree on
# 77% of 200 s; with 26 bits they agree on >= 99.9% (docs/fixed_point.md).
F_SYN = 26
ONE = 1 << F_SYN
F_MEM = 30
MEM_BITS = 37
MEM_MAX = (1 << MEM_BITS) - 1
F_ASE = 16
ASE_BITS = 24
F_TD = 16
TD_ONE = 1 << F_TD
CONST_BITS = 20
TD_CONST_BITS = 24    # once-a-second TD path: gamma V(S1) = 1.98 = V(S0) to the last bit
Y_TO_MEM = F_MEM - F_SYN            # y (UQ0.26) -> membrane (UQ7.30): << 4
L5_PRODUCT_SHIFT = F_SYN + F_ASE - F_MEM  # y * ASE (UQ8.42) -> UQ8.30: >> 12


def const(c: float, bits: int = CONST_BITS) -> tuple[int, int]:
    """(k, s) with k = round(c 2^s) < 2^bits and s as large as that allows; c > 0."""
    if not (math.isfinite(c) and c > 0):
        raise ValueError(f"a fixed-point constant must be positive and finite, not {c!r}")
    s = math.floor(math.log2((2 ** bits - 1) / c))
    k = round(c * 2 ** s)
    if k >= 2 ** bits:
        s -= 1
        k = round(c * 2 ** s)
    if s < 1:
        raise ValueError(f"constant {c!r} too large for {bits}-bit fixed point")
    return k, s


def mulc(v: int, k: int, s: int) -> int:
    return (v * k + (1 << (s - 1))) >> s


@dataclass(frozen=True)
class FixedParams:
    """Integer constants of the golden model, each derived from a ControllerParams field."""
    # per synapse class (arrays indexed by class id)
    k_rec: np.ndarray
    s_rec: np.ndarray
    k_in: np.ndarray
    s_in: np.ndarray
    k_fac: np.ndarray
    s_fac: np.ndarray
    facil: np.ndarray
    use: np.ndarray
    theta: np.ndarray      # threshold of a neuron normalised by this class, UQ7.30
    reset: np.ndarray      # reset potential, same units
    # neuron
    k_leak: int
    s_leak: int
    refractory: int
    k_gate: int            # layer-4 gate input: ASE_gate / ASE_layer4
    s_gate: int
    # receptors, in 1/phase_units_per_ms ms
    phase_step: int
    phase_at_zero: int
    phase_per_mm: int
    d_max_mm: int          # model.frame.D_MAX_M in whole mm
    orient_phase: np.ndarray
    decision_phase: np.ndarray
    # learning (SQ4.16 / UQ8.16)
    ase_init: int
    ase_max: int
    k_eta: int
    s_eta: int
    k_gamma: int
    s_gamma: int
    v0: int
    v_coef: np.ndarray     # integers, (epochs, 2)
    epoch_ticks: int
    epochs: int
    front_far_mm: int
    forward_offset_mm: int
    k_per_mm: int          # reward per mm of dfront
    s_per_mm: int
    k_seventh: int         # 1/7 of the reward scale (13)
    s_seventh: int
    turn_near_mm: int
    turn_far_mm: int
    turn_ideal_toward: int
    turn_ideal_away: int
    turn_small_difference: int
    winner_interrupt: int  # protocol variants (LearningParams), 0/1 flags and ticks
    start_hold_ticks: int
    turn_epoch_ticks: int
    regime_from_start: int
    regime_from_layer1: int
    relearn_ticks: int
    relearn_progress_mm: int  # LearningParams.relearn_progress_m; 0: off
    turn_from_start: int
    away_first: int        # LearningParams.away_first: the movement orders (selforg)
    forward_stop_mm: int   # LearningParams.forward_stop_m; 0: off
    # activity and motor
    act_shift: int
    act_inc: int
    act_max: int
    act_hysteresis: int
    motor_window: int
    persist_l1: int        # MotorParams.persist_until_layer1_change, stop_at_layer1_change
    stop_l1: int


def derive(p: ControllerParams = DEFAULT) -> FixedParams:
    n = len(p.synapses)
    k_rec, s_rec, k_in, s_in, k_fac, s_fac = (np.zeros(n, np.int64) for _ in range(6))
    facil, use, theta, reset = (np.zeros(n, np.int64) for _ in range(4))
    dt = 1.0
    neu = p.neuron
    for i, c in enumerate(p.synapses):
        k_rec[i], s_rec[i] = const(dt / c.tau_rec_ms)
        k_in[i], s_in[i] = const(dt / c.tau_in_ms)
        if c.facilitating:
            k_fac[i], s_fac[i] = const(dt / c.tau_facil_ms)
            facil[i] = 1
        else:
            s_fac[i] = 1
        use[i] = round(c.u_se * ONE)
        # layer 5 is normalised by R x 1 nA, every other class by R x its own ASE
        unit_mv = neu.r_in_mohm * (1.0 if c.name == "layer5" else c.ase_na)
        if unit_mv <= 0:
            raise ValueError(f"synapse class {c.name!r} needs a positive ASE to normalise by")
        theta[i] = round(neu.threshold_mv / unit_mv * 2 ** F_MEM)
        reset[i] = round(neu.reset_mv / unit_mv * 2 ** F_MEM)
        if theta[i] > MEM_MAX:
            raise ValueError(f"threshold of class {c.name!r} overflows the membrane format")
    k_leak, s_leak = const(dt / neu.tau_mem_ms)
    # the largest membrane input: every layer-4 neuron into one layer-5 neuron at the ASE cap;
    # (I - u) * k_leak must fit the golden model's int64
    ase_cap = round(p.learning.ase_max_na * 2 ** F_ASE)
    i_max = max((N_L4 * ase_cap * ONE) >> L5_PRODUCT_SHIFT, MEM_MAX)
    if i_max * k_leak >= 2 ** 63:
        raise ValueError(f"LearningParams.ase_max_na={p.learning.ase_max_na!r} lets the layer-5 "
                         f"input overflow the 64-bit membrane update")
    k_gate, s_gate = const(p.synapse("decision_gate").ase_na / p.synapse("layer4").ase_na)

    r = p.receptors
    units = r.phase_units_per_ms
    per_mm = units * r.isi_per_m / 1000.0
    at_zero = units * r.isi_at_zero_ms
    if per_mm != round(per_mm) or at_zero != round(at_zero):
        raise ValueError(f"ReceptorParams: (15) must map whole mm to whole phase units; "
                         f"{units} units/ms x {r.isi_per_m} ms/m gives {per_mm} per mm")

    def phase(ms: float) -> int:
        v = units * ms
        if v != round(v):
            raise ValueError(f"ISI {ms!r} ms is not a whole number of phase units")
        return round(v)

    lp = p.learning
    for a, b in lp.v_coef:
        if a != round(a) or b != round(b):
            raise ValueError(f"LearningParams.v_coef must be integers for the golden model, not {lp.v_coef}")
    k_eta, s_eta = const(lp.eta_na * 2 ** (F_ASE - F_TD))
    k_gamma, s_gamma = const(lp.gamma, TD_CONST_BITS)
    k_mm, s_mm = const(TD_ONE / 1000.0)
    k_7, s_7 = const(TD_ONE / 7.0)
    act = p.activity
    return FixedParams(
        k_rec=k_rec, s_rec=s_rec, k_in=k_in, s_in=s_in, k_fac=k_fac, s_fac=s_fac,
        facil=facil, use=use, theta=theta, reset=reset,
        k_leak=k_leak, s_leak=s_leak, refractory=neu.refractory_ms,
        k_gate=k_gate, s_gate=s_gate,
        phase_step=units, phase_at_zero=round(at_zero), phase_per_mm=round(per_mm),
        d_max_mm=round(D_MAX_M * 1000),
        orient_phase=np.array([phase(v) for v in r.orient_isi_ms], np.int64),
        decision_phase=np.array([phase(v) for v in r.decision_isi_ms], np.int64),
        ase_init=round(lp.ase_init_na * 2 ** F_ASE),
        ase_max=min(round(lp.ase_max_na * 2 ** F_ASE), 2 ** ASE_BITS - 1),
        k_eta=k_eta, s_eta=s_eta, k_gamma=k_gamma, s_gamma=s_gamma,
        v0=round(lp.v0 * TD_ONE),
        v_coef=np.array(lp.v_coef, np.int64).reshape(lp.epochs, 2),
        epoch_ticks=lp.epoch_ms, epochs=lp.epochs,
        front_far_mm=round(lp.front_far_m * 1000),
        forward_offset_mm=round(lp.forward_offset * 1000),
        k_per_mm=k_mm, s_per_mm=s_mm, k_seventh=k_7, s_seventh=s_7,
        turn_near_mm=round(lp.turn_near_m * 1000), turn_far_mm=round(lp.turn_far_m * 1000),
        turn_ideal_toward=lp.turn_ideal_toward, turn_ideal_away=lp.turn_ideal_away,
        turn_small_difference=round(lp.turn_small_difference_na * 2 ** F_ASE),
        winner_interrupt=int(lp.interrupt_on_winner_change), start_hold_ticks=lp.start_hold_ms,
        turn_epoch_ticks=lp.turn_epoch_ms or lp.epoch_ms,
        regime_from_start=int(lp.regime_from_start),
        regime_from_layer1=int(lp.regime_from_layer1), relearn_ticks=lp.relearn_after_ms,
        relearn_progress_mm=round(lp.relearn_progress_m * 1000),
        turn_from_start=int(lp.turn_from_start), away_first=int(lp.away_first),
        forward_stop_mm=round(lp.forward_stop_m * 1000),
        act_shift=act.decay_shift, act_inc=act.increment, act_max=2 ** act.bits - 1,
        act_hysteresis=act.hysteresis,
        motor_window=p.motor.window_ms,
        persist_l1=int(p.motor.persist_until_layer1_change),
        stop_l1=int(p.motor.stop_at_layer1_change),
    )
