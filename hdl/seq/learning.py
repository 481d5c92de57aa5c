"""The sequencer program's learning blocks: `model.blocks.learning.step` with the TD arithmetic
of `model.golden.td`, `model.blocks.selforg.connect_layer5` and `model.blocks.motor.step`.

Each ``if`` of the golden code is a predicated region (`Builder.when`) on a 0/1 register, so the
code reads as the golden functions do; ``g`` is the program generator (`hdl.seq.program`).
"""

from __future__ import annotations

from model import topology as T
from model.blocks import learning as protocol
from model.blocks.receptors import TURN_VALUE_MAX
from model.fixed import TD_ONE
from model.state import EP_CHANGED, EP_L1, EP_L4, EP_MOVEMENT, EP_RUNNING, EP_TICK

from .asm import INDEX, ZERO

__all__ = ["learning_step", "connect_layer5", "motor_and_clock"]

N_L4 = T.N_L4                    # the (L4, movement) arrays: movement m at m * N_L4 + j


def _mark_epoch_start(g) -> None:
    """learning._mark_epoch_start: ep[3] = ep[4] = 0, ep[5:9] = the active layer-1 neurons."""
    b, R = g.b, g.R
    a = b.reg("a")
    b.st(R["ep"], ZERO, EP_TICK)
    b.st(R["ep"], ZERO, EP_CHANGED)
    for i, c in enumerate(T.L1_CLUSTERS):
        b.ld(a, R["active"], c)
        b.st(R["ep"], a, EP_L1 + i)
    b.free(a)


def _regime(g, rg) -> None:
    """receptors.turn_regime: -1 / 0 / +1 from min(d_side, d_front) against the bounds."""
    b, R, C = g.b, g.R, g.L.C
    d, t, f = b.regs("d", "t", "follow")
    b.ld(d, R["frame"], 0)
    b.ld(t, R["frame"], 2)
    b.ld(f, R["frame"], 4)
    b.cmov(d, t, f)
    b.ld(t, R["frame"], 1)
    b.min(d, d, t)
    b.slt(rg, d, int(C.turn_near))
    b.li(t, int(C.turn_far))
    b.slt(t, t, d)
    b.sub(rg, t, rg)
    b.free(d, t, f)


def _layer1_regime(g, out, regime, follow) -> None:
    """learning.layer1_regime (C.regime_from_layer1)."""
    b, R = g.b, g.R
    fr, sd, near, far, t, none = b.regs("front", "side", "near", "far", "t", "none")
    b.ld(fr, R["active"], T.C_FRONT)
    b.ld(sd, R["active"], T.C_LEFT, follow)           # L1_CLUSTERS[1 + follow]
    b.mul(t, follow, 3)                               # SIDE_NEURONS[follow] = base + 3 follow
    b.add(near, t, T.SIDE_NEURONS[0][0])
    b.add(far, t, T.SIDE_NEURONS[0][2])
    b.seq(near, sd, near)
    b.seq(far, sd, far)
    b.slt(none, sd, 0)
    b.sub(out, far, near)                             # near -1, far +1, target 0
    b.cmov(out, regime, none)
    b.seq(t, fr, T.FRONT_NEURONS[0])
    b.li(fr, -1)
    b.cmov(out, fr, t)
    b.free(fr, sd, near, far, t, none)


def _track_winners(g, regime, follow) -> None:
    """learning._track_winners: the layer-4 winners and how long they held; relearning."""
    b, R, C = g.b, g.R, g.L.C
    w, hw, ht, same, t = b.regs("w", "hw", "ht", "same", "t")
    with b.loop(2):                                   # INDEX = side
        b.ld(w, R["active"], T.C_L4[0], INDEX)
        b.ld(hw, R["hold"], protocol.HOLD_WINNER, INDEX)
        b.ld(ht, R["hold"], protocol.HOLD_TICKS, INDEX)
        b.seq(same, w, hw)
        b.slt(t, ht, int(C.start_hold_ticks))
        b.and_(t, t, same)
        b.add(ht, ht, t)                              # held: +1 up to start_hold
        b.mul(ht, ht, same)                           # a new winner: 0
        b.st(R["hold"], w, protocol.HOLD_WINNER, INDEX)
        b.st(R["hold"], ht, protocol.HOLD_TICKS, INDEX)
    b.free(w, hw, ht, same, t)
    if C.relearn_ticks == 0:
        return
    e0, reset, out, j, t, comp = b.regs("run", "reset", "out", "j", "t", "comp")
    b.ld(e0, R["ep"], EP_RUNNING)
    g.not_(reset, regime)
    b.or_(reset, reset, e0)
    b.ld(out, R["hold"], protocol.HOLD_OUT)
    b.slt(t, out, int(C.relearn_ticks))
    b.add(out, out, t)
    b.mul(out, out, g.not_(t, reset))                 # regime 0 or an episode: 0
    b.st(R["hold"], out, protocol.HOLD_OUT)
    b.ld(j, R["hold"], protocol.HOLD_WINNER, follow)
    b.ld(comp, R["complete"], -T.L4_BASE[0], j)        # j < 0: read 0 (see below)
    b.slt(t, j, 0)
    b.or_(reset, reset, t)
    g.not_(reset, reset)
    b.and_(reset, reset, comp)
    b.slt(t, out, int(C.relearn_ticks))
    g.not_(t, t)
    b.and_(reset, reset, t)
    with b.when(reset):
        b.st(R["hold"], ZERO, protocol.HOLD_OUT)
        b.st(R["complete"], ZERO, -T.L4_BASE[0], j)
        g.set_k(t, int(C.ase_init))
        for m in range(3):
            b.st(R["ase"], t, m * N_L4 - T.L4_BASE[0], j)
            b.st(R["epoch"], ZERO, m * N_L4 - T.L4_BASE[0], j)
            b.st(R["cut"], ZERO, m * N_L4 - T.L4_BASE[0], j)
    b.free(e0, reset, out, j, t, comp)


def _rewards(g, r_fwd, r_turn, reg, e0, v_abs) -> None:
    """golden.td.reward for both kinds of movement: (12) from d_front, (13) from the closest
    sonar in regime reg (the turn_reward table). C.turn_from_start: v_abs = (13)'s value, and
    while an episode runs (e0) the turn reward is that of `learning.value_from_start`."""
    b, R, C = g.b, g.R, g.L.C
    d, t, idx = b.regs("d", "t", "idx")
    b.ld(d, R["frame"], 1)
    b.add(t, d, int(C.forward_offset_mm))
    b.mulc(r_fwd, t, g.k_reg(int(C.k_per_mm)), int(C.s_per_mm))
    b.slt(t, d, int(C.front_far_mm))
    g.not_(t, t)
    b.li(d, TD_ONE)
    b.cmov(r_fwd, d, t)
    b.ld(idx, R["frame"], 4)
    b.mul(idx, idx, 16)
    b.ld(t, R["frame"], 3)
    b.add(idx, idx, t)
    b.mul(t, reg, 32)
    b.add(idx, idx, t)
    if not C.turn_from_start:
        b.ld(r_turn, g.ROM["turn_reward"], 32, idx)
        b.free(d, t, idx)
        g.free_k()
        return
    b.ld(v_abs, g.ROM["turn_value"], 32, idx)
    b.ld(idx, R["hold"], protocol.HOLD_VALUE)
    b.sub(idx, v_abs, idx)
    b.add(idx, idx, protocol.TURN_KEPT)
    b.slt(t, idx, 0)
    b.li(d, 0)
    b.cmov(idx, d, t)
    b.slt(t, idx, TURN_VALUE_MAX + 1)
    g.not_(t, t)
    b.li(d, TURN_VALUE_MAX)
    b.cmov(idx, d, t)
    b.mov(d, v_abs)
    b.cmov(d, idx, e0)
    b.ld(r_turn, g.ROM["value_reward"], 0, d)
    b.free(d, t, idx)
    g.free_k()


def learning_step(g) -> None:
    """learning.step: winners, the running episode's epoch (TD update (10)-(11), interruption,
    the cut rules at its end; unscored on a vetoed tick), then a new episode at a layer-4
    output spike."""
    b, R, C = g.b, g.R, g.L.C
    regime, follow, reg, r_fwd, r_turn = b.regs("regime", "follow", "reg", "r_fwd", "r_turn")
    _regime(g, regime)
    b.ld(follow, R["frame"], 4)
    _track_winners(g, regime, follow)
    if C.regime_from_layer1:
        t = b.reg("t")
        _layer1_regime(g, t, regime, follow)
        b.mov(regime, t)
        b.free(t)
    b.mov(reg, regime)
    e0 = b.reg("run")
    b.ld(e0, R["ep"], EP_RUNNING)
    if C.regime_from_start:
        t = b.reg("t")
        b.ld(t, R["hold"], protocol.HOLD_REGIME)
        b.cmov(reg, t, e0)
        b.free(t)
    v_abs = b.reg("v_abs") if C.turn_from_start else None
    _rewards(g, r_fwd, r_turn, reg, e0, v_abs)
    b.free(reg)
    with b.when(e0):
        _episode_epoch(g, r_fwd, r_turn)
    b.free(e0)
    _episode_start(g, r_fwd, r_turn, regime, v_abs)
    b.free(regime, follow, r_fwd, r_turn)
    if v_abs is not None:
        b.free(v_abs)


def _episode_epoch(g, r_fwd, r_turn) -> None:
    """The running episode's tick: its epoch scored at its end (TD update (10)-(11); the TD log
    is not kept), then interrupted, finished or a new epoch marked; on a vetoed tick (the
    frame's ``vetoed``) ended unscored instead: the movement finished and cut, the latched
    movement cleared. Either way a finished movement's cut rules (`_finish`) run in one region,
    on the ASE as it is then; a forward ended by the forward stop is cut after them."""
    b, R, C = g.b, g.R, g.L.C
    j, m, tk, chg, a, c, mj = b.regs("j", "m", "tick", "changed", "a", "c", "mj")
    vetoed, fin = b.regs("vetoed", "finished")
    b.ld(j, R["ep"], EP_L4)
    b.ld(m, R["ep"], EP_MOVEMENT)
    b.ld(tk, R["ep"], EP_TICK)
    b.add(tk, tk, 1)
    b.st(R["ep"], tk, EP_TICK)
    b.ld(chg, R["ep"], EP_CHANGED)
    for i, cl in enumerate(T.L1_CLUSTERS):                 # _l1_changed
        b.ld(a, R["active"], cl)
        b.ld(c, R["ep"], EP_L1 + i)
        b.seq(a, a, c)
        g.not_(a, a)
        b.or_(chg, chg, a)
    if C.winner_interrupt:
        b.li(c, T.N_L3 - 1)
        b.slt(c, c, j)                                    # j // N_L3
        b.ld(a, R["active"], T.C_L4[0], c)
        b.sub(a, a, j)
        b.seq(a, a, T.L4_BASE[0])
        g.not_(a, a)
        b.or_(chg, chg, a)
    b.st(R["ep"], chg, EP_CHANGED)
    b.seq(tk, tk, int(C.epoch_ticks))
    stop = None
    if C.forward_stop_mm:            # C.forward_stop: a forward at dfront <= the stop ends now
        stop = b.reg("stop")
        b.ld(stop, R["frame"], 1)
        b.slt(stop, stop, int(C.forward_stop_mm) + 1)
        b.seq(a, m, protocol.FORWARD)
        b.and_(stop, stop, a)
        b.or_(tk, tk, stop)
    b.in_(vetoed, "vetoed")
    g.not_(c, vetoed)
    b.and_(tk, tk, c)                                     # a vetoed epoch is not scored
    b.mov(fin, vetoed)                                    # or the last epoch scored, below
    b.mul(mj, m, N_L4)
    b.add(mj, mj, j)
    b.ld(a, R["ase"], 0, mj)
    with b.when(tk):
        t, r, rp, vp, c0, c1, v, d = b.regs("t", "r", "r_prev", "v_prev", "c0", "c1", "v", "delta")
        b.ld(t, R["epoch"], 0, mj)
        b.add(t, t, 1)
        b.mov(r, r_turn)
        b.seq(c0, m, protocol.FORWARD)
        b.cmov(r, r_fwd, c0)
        b.ld(rp, R["r_prev"], 0, mj)
        b.ld(vp, R["v_prev"], 0, mj)
        b.ld(c0, g.ROM["v_coef"], -1, t)
        b.ld(c1, g.ROM["v_coef"], int(C.epochs) - 1, t)
        b.mul(v, r, c0)                                   # (14)
        b.mul(c1, rp, c1)
        b.add(v, v, c1)
        b.mulc(d, v, g.k_reg(int(C.k_gamma)), int(C.s_gamma))
        b.add(d, d, r)
        b.sub(d, d, vp)                                   # (10)
        b.mulc(d, d, g.k_reg(int(C.k_eta)), int(C.s_eta))
        b.add(a, a, d)                                    # (11)
        b.max(a, a, 0)
        b.min(a, a, g.k_reg(int(C.ase_max)))
        b.st(R["ase"], a, 0, mj)
        b.st(R["r_prev"], r, 0, mj)
        b.st(R["v_prev"], v, 0, mj)
        if stop is not None:         # the stopped forward is finished: epoch[j, m] = epochs
            b.li(c0, int(C.epochs))
            b.cmov(t, c0, stop)
        b.st(R["epoch"], t, 0, mj)
        g.free_k()
        b.seq(fin, t, int(C.epochs))
        if stop is not None:
            with b.when(stop):
                b.st(R["motor"], ZERO, 0)                 # the latched forward does not go on
        g.not_(t, fin)
        b.and_(rp, t, chg)
        with b.when(rp):
            b.st(R["ep"], ZERO, EP_RUNNING)               # interrupted
        g.not_(chg, chg)
        b.and_(t, t, chg)
        with b.when(t):
            _mark_epoch_start(g)
        b.free(t, r, rp, vp, c0, c1, v, d)
    with b.when(vetoed):                                  # not scored: finished, and cut
        b.li(c, int(C.epochs))
        b.st(R["epoch"], c, 0, mj)
        b.st(R["motor"], ZERO, 0)                         # the latched movement is cleared
    with b.when(fin):
        _finish(g, j, m, a)
        b.st(R["ep"], ZERO, EP_RUNNING)
    if stop is not None:
        b.or_(vetoed, vetoed, stop)                       # a stopped forward is cut too
    with b.when(vetoed):                                  # after the cut rules' writes
        b.li(c, 1)
        b.st(R["cut"], c, 0, mj)
    b.free(j, m, tk, chg, a, c, mj, vetoed, fin)
    if stop is not None:
        b.free(stop)


def _finish(g, j, m, a_new) -> None:
    """learning._finish with golden.td.forward_cut / turn_cut."""
    b, R, C = g.b, g.R, g.L.C
    fwd, t, e1, e2, al, ar = b.regs("fwd", "t", "e1", "e2", "al", "ar")
    b.seq(fwd, m, protocol.FORWARD)
    g.set_k(t, int(C.ase_init))
    b.slt(t, a_new, t)
    b.and_(t, t, fwd)
    with b.when(t):
        b.li(t, 1)
        b.st(R["cut"], t, 0, j)
    b.ld(e1, R["epoch"], N_L4, j)
    b.ld(e2, R["epoch"], 2 * N_L4, j)
    b.seq(e1, e1, int(C.epochs))
    b.seq(e2, e2, int(C.epochs))
    b.and_(e1, e1, e2)
    g.not_(fwd, fwd)
    b.and_(e1, e1, fwd)
    with b.when(e1):
        b.ld(al, R["ase"], N_L4, j)
        b.ld(ar, R["ase"], 2 * N_L4, j)
        b.sub(t, al, ar)
        b.sub(e2, ZERO, t)
        b.max(t, t, e2)                                   # |a_left - a_right|
        b.slt(t, t, int(C.turn_small_difference))
        b.slt(e2, al, ar)
        b.or_(e2, e2, t)
        b.st(R["cut"], e2, N_L4, j)                        # bit 0: left
        b.slt(e2, al, ar)
        g.not_(e2, e2)
        b.or_(e2, e2, t)
        b.st(R["cut"], e2, 2 * N_L4, j)                    # bit 1: right
    b.li(fwd, 1)
    for k in range(3):
        b.ld(t, R["epoch"], k * N_L4, j)
        b.slt(t, t, int(C.epochs))
        g.not_(t, t)
        b.and_(fwd, fwd, t)
    b.st(R["complete"], fwd, 0, j)
    b.free(fwd, t, e1, e2, al, ar)


def _episode_start(g, r_fwd, r_turn, regime, v_abs) -> None:
    """A new episode at the output spike of a layer-4 winner (no episode running);
    C.turn_from_start: a turn's r(S0) is that of value TURN_KEPT, and v_abs is kept as its
    start."""
    b, R, C = g.b, g.R, g.L.C
    idle, n, j, go, t, p, mv, e, o = b.regs("idle", "n", "j", "go", "t", "p", "m", "e", "o3")
    b.ld(idle, R["ep"], EP_RUNNING)
    g.not_(idle, idle)
    with b.loop(2):                                       # INDEX = side
        b.ld(n, R["active"], T.C_L4[0], INDEX)
        b.sub(j, n, T.L4_BASE[0])
        b.ld(go, R["spk_out"], 0, n)                      # n = -1: the zero word
        b.and_(go, go, idle)
        b.slt(t, n, 0)
        b.li(p, 0)
        b.cmov(j, p, t)                                   # a safe index when none is active
        b.ld(t, R["l5_conn"], 0, j)
        b.and_(go, go, t)
        b.ld(t, R["complete"], 0, j)
        g.not_(t, t)
        b.and_(go, go, t)
        b.ld(t, R["hold"], protocol.HOLD_TICKS, INDEX)
        b.slt(t, t, int(C.start_hold_ticks))
        g.not_(t, t)
        b.and_(go, go, t)
        with b.when(go):
            b.ld(o, g.ROM["order"], 0, j)                 # the first movement not yet learned
            b.mul(o, o, 3)                                # in the neuron's order
            b.ld(mv, g.ROM["permutations"], 2, o)
            for k in (1, 0):
                b.ld(p, g.ROM["permutations"], k, o)
                b.mul(e, p, N_L4)
                b.add(e, e, j)
                b.ld(e, R["epoch"], 0, e)
                b.slt(e, e, int(C.epochs))
                b.cmov(mv, p, e)
            b.mul(e, mv, N_L4)
            b.add(e, e, j)
            b.ld(t, R["epoch"], 0, e)
            g.not_(t, t)
            with b.when(t):                               # td.start: r(S0), V(S0)
                if C.turn_from_start:
                    b.ld(t, g.ROM["value_reward"], protocol.TURN_KEPT)
                else:
                    b.mov(t, r_turn)
                b.seq(p, mv, protocol.FORWARD)
                b.cmov(t, r_fwd, p)
                b.st(R["r_prev"], t, 0, e)
                g.set_k(t, int(C.v0))
                b.st(R["v_prev"], t, 0, e)
            b.st(R["hold"], regime, protocol.HOLD_REGIME)
            if C.turn_from_start:
                b.st(R["hold"], v_abs, protocol.HOLD_VALUE)
            b.li(t, 1)
            b.st(R["ep"], t, EP_RUNNING)
            b.st(R["ep"], j, EP_L4)
            b.st(R["ep"], mv, EP_MOVEMENT)
            _mark_epoch_start(g)
            b.ld(t, g.ROM["bit"], 0, mv)
            b.st(R["motor"], t, 0)
            b.st(R["motor"], ZERO, 1)
            b.li(idle, 0)                                 # the other side waits
    b.free(idle, n, j, go, t, p, mv, e, o)


def connect_layer5(g) -> None:
    """selforg.connect_layer5: a layer-4 neuron's first output spike connects it to layer 5
    (only a cluster's active neuron has output spikes, activity.gate_layer4)."""
    b, R, C = g.b, g.R, g.L.C
    n, j, go, t, a0 = b.regs("n", "j", "go", "t", "ase0")
    g.set_k(a0, int(C.ase_init))
    with b.loop(2):                                       # INDEX = side
        b.ld(n, R["active"], T.C_L4[0], INDEX)
        b.ld(go, R["spk_out"], 0, n)
        b.sub(j, n, T.L4_BASE[0])
        b.slt(t, n, 0)
        b.cmov(j, ZERO, t)
        b.ld(t, R["l5_conn"], 0, j)
        g.not_(t, t)
        b.and_(go, go, t)
        with b.when(go):
            b.li(t, 1)
            b.st(R["l5_conn"], t, 0, j)
            b.st(R["t_live"], t, T.T_L5, j)
            for m in range(3):
                b.st(R["ase"], a0, m * N_L4, j)
                b.st(R["epoch"], ZERO, m * N_L4, j)
                b.st(R["cut"], ZERO, m * N_L4, j)
    b.free(n, j, go, t, a0)


def motor_and_clock(g) -> None:
    """motor.step (the layer-5 spikes latched after C.motor_window ticks; the learning
    movement overrides), the OUT of the command, the tick counter."""
    b, R, C = g.b, g.R, g.L.C
    fired, t, m0, m1, m2, idle, start = b.regs("fired", "t", "m0", "m1", "m2", "idle", "start")
    b.ld(fired, R["spk"], T.L5_BASE)
    for m in (1, 2):
        b.ld(t, R["spk"], T.L5_BASE + m)
        b.mul(t, t, 1 << m)
        b.or_(fired, fired, t)
    b.ld(m0, R["motor"], 0)
    b.ld(m1, R["motor"], 1)
    b.ld(m2, R["motor"], 2)
    b.seq(idle, m1, 0)
    b.seq(start, fired, 0)
    g.not_(start, start)
    b.and_(start, start, idle)
    b.or_(t, m2, fired)
    g.not_(idle, idle)
    b.cmov(m2, t, idle)                                   # a window open: gather
    b.cmov(m2, fired, start)                              # the first spike opens one
    b.li(t, int(C.motor_window))
    b.cmov(m1, t, start)
    b.slt(idle, ZERO, m1)
    b.sub(t, m1, 1)
    b.cmov(m1, t, idle)
    b.seq(t, m1, 0)
    b.and_(t, t, idle)
    b.cmov(m0, m2, t)                                     # the window closed: latch
    b.st(R["motor"], m0, 0)
    b.st(R["motor"], m1, 1)
    b.st(R["motor"], m2, 2)
    b.ld(t, R["ep"], EP_RUNNING)
    b.ld(m1, R["ep"], EP_MOVEMENT)
    b.ld(m1, g.ROM["bit"], 0, m1)
    b.cmov(m0, m1, t)
    b.out("motor", m0)
    b.ld(t, R["clock"], 0)
    b.add(t, t, 1)
    b.st(R["clock"], t, 0)
    b.free(fired, t, m0, m1, m2, idle, start)
