"""The TD arithmetic of an epoch's end, `model.golden.td.epoch` ((14) V, (10) delta, (11) ASE,
saturating), over the control steps, and `model.golden.td.start` (r(S0), V(S0) = v0) at a
movement's start:

    CTRL0  r = reward(m) (`hdl.lane.reward.Reward`); the episode's first ASE word addressed
    CTRL1  V(St) = v_coef[t - 1] . (r, r_prev[j, m]);  v_prev[j, m] caught
    CTRL2  delta = r + gamma V - v_prev
    CTRL3  ASE + eta delta, clamped to 0..ase_max
    CTRL4  commit (``commit``): ase, r_prev, v_prev of (j, m) written
    CTRL5  a movement's first start (``start``): r_prev, v_prev of (j, m) written

The episode's three ASE words (items 3 l + k of its connection slot l) are read one per step in
CTRL0-2 (at P < 3 they can share a bank), each captured a step later, so that the cut rules of
the commit see all three (``ase``)."""

from __future__ import annotations

import numpy as np
from amaranth.hdl import Array, Cat, Const, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.blocks import learning as LP
from model.fixed import ASE_BITS, FixedParams

from ..consts import bits_for, check_fixed
from ..schedule import CONTROL_CYCLES
from .common import J_BITS, M_BITS, N_MOVES, fields, mul_const, mulc_small, pick, signed_bits
from .memories import Geometry

__all__ = ["TD"]


class TD(wiring.Component):
    """The TD datapath of the running episode (j, m).

    Parameters
    ----------
    fixed : FixedParams
        v_coef, k_gamma, s_gamma, k_eta, s_eta, ase_max, v0, epochs.
    td : hdl.controller.TdRanges
        The value ranges: r_bits, v_bits, delta, ase_raw.
    geometry : Geometry
        The memories (`hdl.lane.memories`): the client ``td``.

    Members
    -------
    ctrl : In(CONTROL_CYCLES)
        The one-hot control step.
    j, m, l : In(J_BITS), In(M_BITS), In(J_BITS)
        The episode's layer-4 neuron, movement and connection slot.
    t : In(bits_for(epochs) + 1)
        The epoch that ends, 1..epochs (valid from CTRL1).
    forward, turn, turn_start : In(r_bits)
        The tick's rewards (`hdl.lane.reward.Reward`).
    commit : In(1)
        CTRL4: the epoch ends; write its results.
    start, start_j, start_m : In(1), In(J_BITS), In(M_BITS)
        CTRL5: (start_j, start_m) starts for the first time; write r(S0), V(S0).
    mem : Out(geometry.client("td"))
    r : Out(r_bits)
        r(St) (from CTRL1).
    v : Out(signed(v_bits))
        V(St) (from CTRL2).
    ase_new : Out(ASE_BITS)
        The new ASE of (j, m) (from CTRL4).
    ase : Out(ASE_BITS).array(3)
        The episode's ASE words before the update (from CTRL4).
    """

    def __init__(self, *, fixed: FixedParams, td, geometry: Geometry):
        self._fixed = fx = check_fixed(fixed)
        self._td = td
        self._geo = geometry
        r_bits, v_bits = td.r_bits, td.v_bits
        super().__init__({
            "ctrl": In(CONTROL_CYCLES), "j": In(J_BITS), "m": In(M_BITS), "l": In(J_BITS),
            "t": In(bits_for(fx.epochs) + 1), "forward": In(r_bits), "turn": In(r_bits),
            "turn_start": In(r_bits), "commit": In(1), "start": In(1), "start_j": In(J_BITS),
            "start_m": In(M_BITS), "mem": Out(geometry.client("td")),
            "r": Out(r_bits), "v": Out(signed(v_bits)), "ase_new": Out(ASE_BITS),
            "ase": Out(ASE_BITS).array(N_MOVES)})

    def elaborate(self, platform):
        m = Module()
        fx, td, mem = self._fixed, self._td, self.mem
        P, lg = self._geo.lanes, self._geo.lane_bits
        r_bits, v_bits = td.r_bits, td.v_bits
        ctrl, ep_j, ep_m = self.ctrl, self.j, self.m
        q_r, q_v, q_a, q_ase = self.r, self.v, self.ase_new, self.ase

        # CTRL0: r(St); r_prev, v_prev of j read through the control steps
        with m.If(ctrl[0]):
            m.d.sync += q_r.eq(Mux(ep_m == LP.FORWARD, self.forward, self.turn))
        for req in (mem.r_prev_rd, mem.v_prev_rd):
            m.d.comb += [req.en.eq(ctrl.any()), req.addr.eq(ep_j)]

        # -- CTRL1: V(St) (14) ------------------------------------------------------------------
        rp_w, vp_w = mem.r_prev_rd.data, mem.v_prev_rd.data
        q_vp = Signal(signed(v_bits), name="td_v_prev")
        rp_m = Signal(r_bits, name="td_r_prev")
        m.d.comb += rp_m.eq(pick(fields(rp_w, r_bits, N_MOVES), ep_m))
        item0 = Signal(range(N_MOVES * T.N_L4), name="td_item")
        m.d.comb += item0.eq(mul_const(self.l, N_MOVES))
        a_bank_q = Signal(max(lg, 1), name="td_ase_bank_q")
        a_data = Array(mem.ase_rd[b].data for b in range(P))[a_bank_q]

        def ase_bank(item, b):
            return (item[:lg] == b) if lg else Const(1)
        for k in range(N_MOVES):
            item = item0 + k
            with m.If(ctrl[k]):
                for b in range(P):
                    with m.If(ase_bank(item, b)):
                        m.d.comb += [mem.ase_rd[b].en.eq(1),
                                     mem.ase_rd[b].addr.eq(item >> lg)]
                if lg:
                    m.d.sync += a_bank_q.eq(item[:lg])
            with m.If(ctrl[k + 1]):
                m.d.sync += q_ase[k].eq(a_data)
        with m.If(ctrl[1]):
            m.d.sync += q_vp.eq(pick(fields(vp_w, v_bits, N_MOVES), ep_m).as_signed())
            with m.Switch(self.t):
                for t, (c0, c1) in enumerate(np.asarray(fx.v_coef), start=1):
                    with m.Case(t):
                        m.d.sync += q_v.eq(mul_const(q_r, int(c0)) + mul_const(rp_m, int(c1)))

        # -- CTRL2: delta (10) ----------------------------------------------------------------
        q_delta = Signal(signed(signed_bits(*td.delta)), name="td_delta")
        with m.If(ctrl[2]):
            m.d.sync += q_delta.eq(q_r + mulc_small(q_v, fx.k_gamma, fx.s_gamma) - q_vp)

        # -- CTRL3: ASE (11), saturating -------------------------------------------------------
        ase_m = Signal(ASE_BITS, name="td_ase_m")
        for k in range(N_MOVES):
            with m.If(ep_m == k):          # in CTRL3 the last word is still on the read port
                m.d.comb += ase_m.eq(q_ase[k] if k < N_MOVES - 1 else a_data)
        a_raw = Signal(signed(signed_bits(*td.ase_raw)), name="td_ase_raw")
        m.d.comb += a_raw.eq(ase_m + mulc_small(q_delta, fx.k_eta, fx.s_eta))
        with m.If(ctrl[3]):
            m.d.sync += q_a.eq(Mux(a_raw < 0, 0, Mux(a_raw > fx.ase_max, fx.ase_max, a_raw)))

        # -- CTRL4: the epoch's results ----------------------------------------------------------
        with m.If(self.commit):
            m.d.comb += [mem.r_prev_wr.addr.eq(ep_j), mem.v_prev_wr.addr.eq(ep_j),
                         mem.r_prev_wr.data.eq(Cat(*[q_r] * N_MOVES)),
                         mem.v_prev_wr.data.eq(Cat(*[q_v] * N_MOVES))]
            for req in (mem.r_prev_wr, mem.v_prev_wr):
                m.d.comb += req.en.eq(1 << ep_m)
            item_m = item0 + ep_m
            for b in range(P):
                with m.If(ase_bank(item_m, b)):
                    m.d.comb += [mem.ase_wr[b].addr.eq(item_m >> lg),
                                 mem.ase_wr[b].data.eq(q_a), mem.ase_wr[b].en.eq(1)]

        # -- CTRL5: td.start --------------------------------------------------------------------
        with m.If(self.start):
            s_m = self.start_m
            m.d.comb += [mem.r_prev_wr.addr.eq(self.start_j), mem.v_prev_wr.addr.eq(self.start_j),
                         mem.r_prev_wr.data.eq(Cat(*[Mux(s_m == LP.FORWARD, self.forward,
                                                         self.turn_start)] * N_MOVES)),
                         mem.v_prev_wr.data.eq(Cat(*[Const(fx.v0, signed(v_bits))] * N_MOVES)),
                         mem.r_prev_wr.en.eq(1 << s_m), mem.v_prev_wr.en.eq(1 << s_m)]
        return m
