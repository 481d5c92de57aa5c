"""The controller as a sequencer program: `model.kernel`'s tick, block by block, in its order.

`build(fixed=, seed=)` returns the assembled program (entries ``init`` and ``tick``) and its
`Layout`. Each function below emits one block of the kernel and is named after it; the code is
branch-free (predicated regions for the kernel's ifs, hardware loops for its loops over neurons
and terminals), so a tick always takes the same number of slots: `Program.slots["tick"]`.

Protocol variants (`model.params.LearningParams`) are generated as the fixed parameters ask;
turn epochs other than the epoch are refused, as the lane controller refuses them.
"""

from __future__ import annotations

from model import topology as T
from model.fixed import F_SYN, L5_PRODUCT_SHIFT, MEM_MAX, ONE, Y_TO_MEM, FixedParams
from model.state import EP_L4, EP_MOVEMENT, EP_RUNNING

from . import isa
from .asm import INDEX, ZERO, Builder, Program, Reg
from .layout import N_MOVES, Layout
from .learning import connect_layer5, learning_step, motor_and_clock

__all__ = ["build"]

IMM_LO, IMM_HI = -(1 << (isa.IMM_BITS - 1)), 1 << (isa.IMM_BITS - 1)


class _Gen:
    """A Builder, the layout, and the constants held in registers for the whole program."""

    def __init__(self, fixed: FixedParams, seed: int):
        self.fx = fixed
        self.L = Layout(fixed=fixed, seed=seed)
        self.b = Builder()
        self.R = self.L.ram
        self.ROM = self.L.rom
        self._held: list[Reg] = []

    def k(self, value: int, name: str = "") -> Reg:
        """A new register holding value (`set_k`)."""
        return self.set_k(self.b.reg(name), value)

    def set_k(self, rd: Reg, value: int) -> Reg:
        """rd = value: an immediate, or a ROM word if too wide."""
        if IMM_LO <= value < IMM_HI:
            self.b.li(rd, value)
        else:
            self.b.ld(rd, self.L.const(value))
        return rd

    def k_reg(self, value: int) -> Reg:
        """`k`, the register freed by the next `free_k`."""
        r = self.k(value, "const")
        self._held.append(r)
        return r

    def free_k(self) -> None:
        self.b.free(*self._held)
        self._held.clear()

    def not_(self, rd: Reg, a: Reg) -> Reg:
        return self.b.seq(rd, a, 0)


# ---- blocks -----------------------------------------------------------------------------------

def frame_and_receptors(g: _Gen) -> None:
    """The frame stored (distances clamped to d_max_mm, as GoldenController.encode; the fields
    the frame region holds) and the five receptors: periods (model.golden.receptors.periods),
    then receptors.advance each."""
    b, R, fx = g.b, g.R, g.fx
    d = {}
    for i, port in enumerate(isa.IN_PORTS[:R["frame"].depth]):
        r = b.reg(port)
        b.in_(r, port)
        if i < 3:
            b.min(r, r, int(fx.d_max_mm))
        b.st(R["frame"], r, i)
        d[port] = r
    periods = []
    for port in ("d_front", "d_left", "d_right"):
        p = b.reg("period")
        b.mul(p, d[port], int(fx.phase_per_mm))
        b.add(p, p, int(fx.phase_at_zero))
        periods.append(p)
    idx, p3, p4 = b.regs("idx", "p_orient", "p_decision")
    b.mul(idx, d["follow"], 16)
    b.add(idx, idx, d["closest_sonar"])
    b.ld(p3, g.ROM["orient_phase"], 0, idx)
    b.ld(p4, g.ROM["decision_phase"], 0, d["follow"])
    periods += [p3, p4]
    b.free(idx, *d.values())
    ph, ns, ph2, keep, res, res2, sp = b.regs("ph", "ns", "ph2", "keep", "res", "res2", "sp")
    for r, p in enumerate(periods):
        b.ld(ph, R["rec_phase"], r)
        b.add(ph, ph, int(fx.phase_step))
        b.slt(ns, ph, p)                      # no spike yet
        b.sub(ph2, ph, p)
        b.slt(keep, ph2, p)                   # else restart from 0
        b.li(res2, 0)
        b.cmov(res2, ph2, keep)
        b.mov(res, res2)
        b.cmov(res, ph, ns)
        g.not_(sp, ns)
        b.st(R["rec_phase"], res, r)
        b.st(R["rsp"], sp, r)
    b.free(ph, ns, ph2, keep, res, res2, sp, *periods)


class _Neuron:
    """Registers of the membrane step shared by every neuron."""

    def __init__(self, g: _Gen):
        fx = g.fx
        self.k_leak = g.k(int(fx.k_leak), "k_leak")
        self.mem_max = g.k(MEM_MAX, "mem_max")
        self.refractory = g.k(int(fx.refractory), "refractory")
        self.act_max = g.k(int(fx.act_max), "act_max")

    def free(self, g: _Gen) -> None:
        g.b.free(self.k_leak, self.mem_max, self.refractory, self.act_max)


def membrane(g: _Gen, K: _Neuron, I: Reg, n: int, base: Reg = ZERO) -> None:
    """golden.neuron.step and activity.update_trace for neuron n (+ base), input current I:
    its v, refractory count, trace and this tick's spike stored."""
    b, R, fx = g.b, g.R, g.fx
    v, r, th, a, refr, v1, fire, rn = b.regs(
        "v", "nref", "theta_m1", "act", "refr", "v1", "fire", "rn")
    rs = None if g.L.reset_zero else b.reg("reset")
    b.ld(v, R["nv"], n, base)
    b.ld(r, R["nref"], n, base)
    b.ld(th, g.ROM["theta_m1"], n, base)
    if g.L.reset_zero:
        rs = ZERO
    else:
        b.ld(rs, g.ROM["reset"], n, base)
    b.ld(a, R["act"], n, base)
    b.slt(refr, ZERO, r)                      # refractory: held at reset
    b.sub(v1, I, v)
    b.mulc(v1, v1, K.k_leak, int(fx.s_leak))   # (1), Euler
    b.add(v1, v, v1)
    b.min(v1, v1, K.mem_max)
    b.slt(fire, th, v1)                       # (2): at or above threshold ...
    b.slt(fire, refr, fire)                   # ... and not refractory
    b.or_(refr, refr, fire)
    b.cmov(v1, rs, refr)                      # reset
    b.sub(rn, r, 1)
    b.max(rn, rn, 0)
    b.cmov(rn, K.refractory, fire)            # (3)
    shift = int(fx.act_shift)
    b.mul(a, a, (1 << shift) - 1, shift)      # a - ceil(a / 2^shift) = floor(a (2^shift - 1) / 2^shift)
    b.add(th, a, int(fx.act_inc))
    b.cmov(a, th, fire)
    b.min(a, a, K.act_max)
    b.st(R["nv"], v1, n, base)
    b.st(R["nref"], rn, n, base)
    b.st(R["act"], a, n, base)
    b.st(R["spk"], fire, n, base)
    b.free(v, r, th, a, refr, v1, fire, rn, *(() if rs is ZERO else (rs,)))


def layer5_inputs(g: _Gen, sums: list[Reg]) -> None:
    """I_m = the sum of y ASE over the layer-4 -> layer-5 connections that transmit
    (learning.transmit_mask, from the episode state at the start of the tick; neuron.input_l5):
    every connection of a completed neuron that was not cut, in a loop, then the running
    episode's own connection (its neuron is never complete while it runs, but its term is
    weighted by that too). A connection never made has ASE 0, so l5_conn need not be read."""
    b, R = g.b, g.R
    y, comp, c, a = b.regs("y", "comp", "cut", "ase")
    with b.loop(T.N_L4):
        b.ld(y, R["ty"], T.T_L5, INDEX)
        b.ld(comp, R["complete"], 0, INDEX)
        for m in range(N_MOVES):
            b.ld(c, R["cut"], m * T.N_L4, INDEX)
            b.ld(a, R["ase"], m * T.N_L4, INDEX)
            b.mulc(a, y, a, L5_PRODUCT_SHIFT)
            b.slt(c, c, comp)                 # completed and not cut
            b.mul(a, a, c)
            b.add(sums[m], sums[m], a)
    e0, j, mj, t = b.regs("run", "ep_j", "mj", "t")
    b.ld(e0, R["ep"], EP_RUNNING)
    b.ld(j, R["ep"], EP_L4)
    b.ld(mj, R["ep"], EP_MOVEMENT)
    b.mul(mj, mj, T.N_L4)
    b.add(mj, mj, j)
    b.ld(y, R["ty"], T.T_L5, j)
    b.ld(a, R["ase"], 0, mj)
    b.mulc(a, y, a, L5_PRODUCT_SHIFT)
    b.ld(comp, R["complete"], 0, j)
    b.ld(c, R["cut"], 0, mj)
    b.or_(c, c, comp)
    b.slt(c, c, e0)                           # running, not complete, not cut
    b.mul(a, a, c)
    b.ld(c, R["ep"], EP_MOVEMENT)
    for m in range(N_MOVES):
        b.seq(t, c, m)
        b.mul(t, a, t)                        # (MUL's second operand: 32 bits)
        b.add(sums[m], sums[m], t)
    b.free(y, comp, c, a, e0, j, mj, t)


def neurons(g: _Gen) -> None:
    """The neuron loop of the kernel: input currents (layer 5 from the transmitting
    connections, layer 4 own class + decision gate, the others their two own-class inputs),
    membranes."""
    b, R, fx = g.b, g.R, g.fx
    sums = [g.k(0, f"I{m}") for m in range(N_MOVES)]
    layer5_inputs(g, sums)
    K = _Neuron(g)
    for m in range(N_MOVES):
        membrane(g, K, sums[m], T.L5_BASE + m)
    b.free(*sums)
    # layers 1-4 and the decision neurons: two inputs (-1: the zero word before ty)
    i0, i1, y0, y1 = b.regs("in0", "in1", "y0", "y1")
    k_gate = g.k(int(fx.k_gate) << Y_TO_MEM, "k_gate")
    for lo, hi, gate in ((0, T.L4_BASE[0], False), (T.L4_BASE[0], T.L5_BASE, True)):
        with b.loop(hi - lo):
            b.ld(i0, R["n_in"], lo, INDEX)
            b.ld(i1, R["n_in"], T.N_NEURONS + lo, INDEX)
            b.ld(y0, R["ty"], 0, i0)
            b.ld(y1, R["ty"], 0, i1)
            if gate:                           # neuron.input_from_y + input_from_gate
                b.mul(y0, y0, 1 << Y_TO_MEM)
                b.mulc(y1, y1, k_gate, int(fx.s_gate))
                b.add(y0, y0, y1)
            else:                              # two neuron.input_from_y
                b.add(y0, y0, y1)
                b.mul(y0, y0, 1 << Y_TO_MEM)
            membrane(g, K, y0, lo, INDEX)
    b.free(i0, i1, y0, y1, k_gate)
    K.free(g)


def terminals(g: _Gen) -> None:
    """golden.synapse.step for every terminal, driven by its receptor's spike of this tick or
    its neuron's gated spike of last tick. A terminal that is not live is at rest (x = 1,
    y = U1 = 0) and gets no spike (its neuron is not live, or a layer-4 neuron before its first
    output spike), so the step leaves it as it is: no terminal needs its t_live. The
    receptor-driven terminals run in one loop with their classes' constants from the ROM
    (Layout.shared_shift), every other run of one class in a loop of its own."""
    b, R, fx, L = g.b, g.R, g.fx, g.L
    one = g.k(ONE, "one")
    cls = T.static_tables()["t_cls"]
    shared = L.shared_terminals
    runs = [[shared.start, shared.stop, None]]
    for kk in range(shared.stop, T.N_TERMINALS):
        c = int(cls[kk])
        if runs[-1][2] == c and runs[-1][1] == kk:
            runs[-1][1] = kk + 1
        else:
            runs.append([kk, kk + 1, c])
    x, y, u, sp, z, rec, yin, rel, fac = b.regs(
        "x", "y", "u", "sp", "z", "rec", "y_in", "rel", "fac")
    for lo, hi, c in runs:
        if c is None:
            facil = True
            k_rec, k_in, use, k_fac = b.regs("k_rec", "k_in", "use", "k_fac")
            s_rec, s_in, s_fac = (L.shared_shift[k] for k in ("rec", "in", "fac"))
        else:
            facil = bool(fx.facil[c])
            k_rec = g.k(int(fx.k_rec[c]), "k_rec")
            k_in = g.k(int(fx.k_in[c]), "k_in")
            use = g.k(int(fx.use[c]), "use")
            k_fac = g.k(int(fx.k_fac[c]), "k_fac") if facil else None
            s_rec, s_in, s_fac = int(fx.s_rec[c]), int(fx.s_in[c]), int(fx.s_fac[c])

        def one_terminal(off: int, base: Reg):
            if c is None:
                for reg, name in ((k_rec, "syn_k_rec"), (k_in, "syn_k_in"), (use, "syn_use"),
                                  (k_fac, "syn_k_fac")):
                    b.ld(reg, g.ROM[name], off, base)
            b.ld(x, R["tx"], off, base)
            b.ld(y, R["ty"], off, base)
            b.ld(sp, g.ROM["spk_addr"], off, base)
            b.ld(sp, L.whole_ram, 0, sp)      # rsp or spk_out: spk_addr holds the address
            b.sub(sp, ZERO, sp)               # 0 / -1
            b.add(z, x, y)
            b.sub(z, one, z)                           # z = 1 - x - y
            b.mulc(rec, z, k_rec, s_rec)          # z / tau_rec        (4), (6)
            b.mulc(yin, y, k_in, s_in)            # y / tau_in         (5), (6)
            if facil:
                b.ld(u, R["tu"], off, base)
                b.and_(rel, u, sp)
                b.mulc(rel, x, rel, F_SYN)        # U1 x sp            (4), (5)
                b.sub(fac, one, u)
                b.and_(z, use, sp)
                b.mulc(fac, fac, z, F_SYN)        # U_SE (1 - U1) sp   (7)
                b.mulc(z, u, k_fac, s_fac)        # U1 / tau_facil     (7)
                b.sub(u, u, z)
                b.add(u, u, fac)
                b.st(R["tu"], u, off, base)
            else:
                b.and_(rel, use, sp)
                b.mulc(rel, x, rel, F_SYN)
            b.add(x, x, rec)
            b.sub(x, x, rel)
            b.sub(y, y, yin)
            b.add(y, y, rel)
            b.st(R["tx"], x, off, base)
            b.st(R["ty"], y, off, base)

        if hi - lo == 1:
            one_terminal(lo, ZERO)
        else:
            with b.loop(hi - lo):
                one_terminal(lo, INDEX)
        b.free(k_rec, k_in, use)
        if k_fac is not None:
            b.free(k_fac)
    b.free(x, y, u, sp, z, rec, yin, rel, fac, one)


def find_active(g: _Gen) -> None:
    """activity.find_active: each cluster's argmax trace (lowest index on a tie), then the
    hysteresis against last tick's active neuron."""
    b, R, fx = g.b, g.R, g.fx
    best, ba, a, gt, n, inc, ai, d, keep = b.regs(
        "best", "best_a", "a", "gt", "n", "inc", "a_inc", "d", "keep")
    for c, (base, size) in enumerate(zip(T.CLUSTER_BASE, T.CLUSTER_SIZE)):
        b.li(best, -1)
        b.li(ba, 0)
        with b.loop(size):
            b.ld(a, R["act"], base, INDEX)
            b.slt(gt, ba, a)
            b.add(n, INDEX, base)
            b.cmov(best, n, gt)
            b.max(ba, ba, a)
        b.ld(inc, R["active"], c)
        b.ld(ai, R["act"], 0, inc)            # -1: the zero word before act
        b.sub(d, ba, ai)
        b.slt(d, d, int(fx.act_hysteresis))
        b.slt(keep, ZERO, ai)
        b.and_(keep, keep, d)
        b.cmov(best, inc, keep)
        b.st(R["active"], best, c)
    b.free(best, ba, a, gt, n, inc, ai, d, keep)


def gate_and_output(g: _Gen) -> None:
    """spk_out = this tick's spikes, layer 4 only from its cluster's active neuron
    (activity.gate_layer4)."""
    b, R = g.b, g.R
    s, w, n, e = b.regs("s", "winner", "n", "e")
    for lo, hi in ((0, T.L4_BASE[0]), (T.L5_BASE, T.N_NEURONS)):
        with b.loop(hi - lo):
            b.ld(s, R["spk"], lo, INDEX)
            b.st(R["spk_out"], s, lo, INDEX)
    for side in range(2):
        base = T.L4_BASE[side]
        b.ld(w, R["active"], T.C_L4[side])
        with b.loop(T.N_L3):
            b.ld(s, R["spk"], base, INDEX)
            b.add(n, INDEX, base)
            b.seq(e, n, w)
            b.and_(s, s, e)
            b.st(R["spk_out"], s, base, INDEX)
    b.free(s, w, n, e)


def _both_valid(g: _Gen, rd: Reg, a: Reg, c: Reg) -> Reg:
    """rd = (a >= 0 and c >= 0)."""
    b = g.b
    t = b.reg("t")
    b.slt(rd, a, 0)
    b.slt(t, c, 0)
    b.or_(rd, rd, t)
    g.not_(rd, rd)
    b.free(t)
    return rd


# the clusters of the two sides follow each other at fixed strides (grow's loop over the sides)
assert T.SIDE_NEURONS[1][0] - T.SIDE_NEURONS[0][0] == 3 and T.C_L2[1] == T.C_L2[0] + 1
assert T.L2_BASE[1] - T.L2_BASE[0] == T.N_L2 and T.L3_BASE[1] - T.L3_BASE[0] == T.N_L3
assert T.L4_BASE[1] - T.L4_BASE[0] == T.N_L3 and T.C_L4[1] == T.C_L4[0] + 1
assert T.FRONT_NEURONS[0] == 0 and T.l2_terminal_of(T.SIDE_NEURONS[1][2]) == T.T_L2 + 7


def _first_time(g: _Gen, ok: Reg, pair: Reg, side_offset: Reg, layer: str, base: int, regs):
    """Growth's test, in the loop over the sides: ok &= the map of ``layer`` ("2", "3") has
    no neuron for ``pair`` yet (map{layer}[side, pair] < 0, at ``base`` + the safe pair +
    ``side_offset``) and the side's count is below the layer's size; ``cnt`` is that count.
    Returns the emitter of the growth's own step (in the region predicated on ok): the map
    entry and the count."""
    b, R = g.b, g.R
    safe, mp, cnt, t = regs
    size = {"2": T.N_L2, "3": T.N_L3}[layer]
    b.li(safe, 0)
    b.cmov(safe, pair, ok)                    # (not ok: some word is read, and not used)
    b.add(safe, safe, side_offset)
    b.ld(mp, R[f"map{layer}"], base, safe)
    b.ld(cnt, R[f"cnt{layer}"], 0, INDEX)
    b.slt(mp, mp, 0)
    b.and_(ok, ok, mp)
    b.slt(t, cnt, size)
    b.and_(ok, ok, t)

    def grow_step():
        b.st(R[f"map{layer}"], cnt, base, safe)
        b.add(t, cnt, 1)
        b.st(R[f"cnt{layer}"], t, 0, INDEX)
    return grow_step


def grow(g: _Gen) -> None:
    """selforg.grow: layer-2 and layer-3 neurons (with their layer-4 neighbours) grown the first
    time their inputs are active together; a loop over the two sides (INDEX = side)."""
    b, R = g.b, g.R
    o0 = T.ORIENT_NEURONS[0]
    one = g.k(1, "one")
    front, sd, ok, pair, safe, mp, cnt, t, n, s3, s6, s18 = b.regs(
        "front", "side", "ok", "pair", "safe", "map", "cnt", "t", "n", "side3", "side6",
        "side18")
    with b.loop(2):
        b.mul(s3, INDEX, 3)
        b.mul(s6, INDEX, T.N_L2)
        b.mul(s18, INDEX, T.N_L3)
        # layer 2: the pair (front, side) of layer-1 neurons
        b.ld(front, R["active"], T.C_FRONT)
        b.ld(sd, R["active"], T.C_LEFT, INDEX)
        _both_valid(g, ok, front, sd)
        b.mul(pair, front, 3)                           # (front - D) 3 + side - A/F
        b.add(pair, pair, sd)
        b.sub(pair, pair, s3)
        new = _first_time(g, ok, pair, s6, "2", -T.SIDE_NEURONS[0][0], (safe, mp, cnt, t))
        with b.when(ok):
            new()
            b.add(n, cnt, s6)
            b.add(t, front, T.T_L2)                     # the terminals of D, E, A-C, F-H
            b.st(R["n_in"], t, T.L2_BASE[0], n)
            b.add(t, sd, T.T_L2)
            b.st(R["n_in"], t, T.N_NEURONS + T.L2_BASE[0], n)
            b.st(R["n_live"], one, T.L2_BASE[0], n)
            b.st(R["t_live"], one, T.T_L3_L2, n)        # cnt + 6 side
        # layer 3 (an orientation and a layer-2 neuron), its layer-4 neighbour, the gate
        b.ld(front, R["active"], T.C_ORIENT)
        b.ld(sd, R["active"], T.C_L2[0], INDEX)
        _both_valid(g, ok, front, sd)
        b.sub(pair, front, o0)
        b.mul(pair, pair, T.N_L2)
        b.add(pair, pair, sd)
        b.sub(pair, pair, s6)
        new = _first_time(g, ok, pair, s18, "3", -T.L2_BASE[0], (safe, mp, cnt, t))
        with b.when(ok):
            new()
            b.add(n, cnt, s18)                          # i + 18 side
            b.add(t, front, T.T_L3_ORIENT - o0)
            b.st(R["n_in"], t, T.L3_BASE[0], n)
            b.add(t, sd, T.T_L3_L2 - T.L2_BASE[0])
            b.st(R["n_in"], t, T.N_NEURONS + T.L3_BASE[0], n)
            b.st(R["n_live"], one, T.L3_BASE[0], n)
            b.st(R["t_live"], one, T.T_L4, n)
            b.add(t, n, T.T_L4)
            b.st(R["n_in"], t, T.L4_BASE[0], n)
            b.add(t, INDEX, T.T_GATE)
            b.st(R["n_in"], t, T.N_NEURONS + T.L4_BASE[0], n)
            b.st(R["n_live"], one, T.L4_BASE[0], n)
    b.free(one, front, sd, ok, pair, safe, mp, cnt, t, n, s3, s6, s18)


def build(*, fixed: FixedParams, seed: int = 0) -> tuple[Program, Layout]:
    if not isinstance(fixed, FixedParams):
        raise TypeError(f"fixed must be a model.fixed.FixedParams, not {fixed!r}")
    if fixed.turn_epoch_ticks != fixed.epoch_ticks:
        raise ValueError(f"the sequencer does not implement turn epochs of their own: "
                         f"turn_epoch_ticks = {fixed.turn_epoch_ticks} must be "
                         f"{fixed.epoch_ticks}")
    if fixed.persist_l1 or fixed.stop_l1:
        raise ValueError("the sequencer does not implement the movement held until layer 1 "
                         "changes (MotorParams.persist_until_layer1_change); it must be off")
    if fixed.relearn_progress_mm:
        raise ValueError("the sequencer does not implement relearning's count restarted on "
                         "progress (LearningParams.relearn_progress_m); it must be 0")
    g = _Gen(fixed, seed)
    g.b.entry("init")
    init(g)
    g.b.halt()
    g.b.entry("tick")
    for block in (frame_and_receptors, neurons, terminals, find_active,
                  gate_and_output, grow, learning_step, connect_layer5, motor_and_clock):
        g.b.mark(block.__name__)
        block(g)
    g.b.halt()
    return g.b.assemble(), g.L


def init(g: _Gen) -> None:
    """The golden state after reset (model.controller.initial_state, new_hold) in every RAM word
    the program uses: zero first, then the non-zero initial values."""
    b, R = g.b, g.R
    with b.loop(g.L.ram_used):
        b.st(g.L.whole_ram, ZERO, 0, INDEX)
    one = g.k(ONE, "one")
    with b.loop(T.N_TERMINALS):
        b.st(R["tx"], one, 0, INDEX)
    b.li(one, 1)
    t_live0 = [k for k in range(T.N_TERMINALS) if k < T.T_L3_L2 or T.T_GATE <= k < T.T_GATE + 2]
    for k in t_live0:
        b.st(R["t_live"], one, k)
    for n in list(range(T.L2_BASE[0])) + list(range(T.L5_BASE, T.N_NEURONS)):
        b.st(R["n_live"], one, n)
    m1 = g.k(-1, "minus1")
    for name, depth in (("n_in", 2 * T.N_NEURONS), ("active", T.N_CLUSTERS),
                        ("map2", 2 * T.N_L2), ("map3", 2 * T.N_L3)):
        with b.loop(depth):
            b.st(R[name], m1, 0, INDEX)
    n_in = T.static_tables()["n_in"]
    t = b.reg("t")
    for n in range(T.N_NEURONS):
        for i in range(2):
            if n_in[n, i] >= 0:
                b.li(t, int(n_in[n, i]))
                b.st(R["n_in"], t, i * T.N_NEURONS + n)
    from model.controller import new_hold
    for i, v in enumerate(new_hold()):
        if v:
            b.li(t, int(v))
            b.st(R["hold"], t, i)
    b.free(one, m1, t)

