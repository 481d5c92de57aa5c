"""Self-organisation: `model.blocks.selforg.grow` (layers 2-4) in CTRL0 and
`model.blocks.selforg.connect_layer5` in CTRL5-6, with the slot bookkeeping of the lanes.

A grown neuron takes the next free neuron slot, a grown terminal the next free terminal slot,
in queue order; their slot words, terminal info words and slot-map entries are written one a
cycle after CTRL0 (the neuron queue in CTRL1-6, the terminal queue in CTRL1-4, connect_layer5's
terminals in CTRL5-6). The active neuron of a cluster is -1 or one of its members, so the offsets
below are in range whenever the growth condition holds."""

from __future__ import annotations

from amaranth.hdl import Cat, Module, Signal, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T

from .. import schedule
from ..consts import bits_for, rom
from .common import (J_BITS, N_SLOTS, NEURON_BITS, NID, TERM_BITS, TID, bit_vector, fires,
                     layer4_offset, mul_const, pick)
from .episode import Connection
from .memories import Geometry

__all__ = ["Growth"]


class Growth(wiring.Component):
    """Layers 2-4, the layer-5 connections, and which items are live in which slots.

    Parameters
    ----------
    geometry : Geometry
        The memories: the client ``growth`` (slot words, terminal info words, slot maps).
    n_live, t_live : sequence of int
        The live neurons and terminals after reset.
    t_fixed : sequence of int
        The always-live terminals in slot order.
    term_infos : sequence of int
        The terminal info word of every terminal (`hdl.controller.term_info`): a ROM.

    Members
    -------
    ctrl : In(CONTROL_CYCLES)
    active : In(ArrayLayout(NID, N_CLUSTERS))
        The tick's active neurons (`hdl.lane.activity.Activity.active_now`).
    spk_out : In(N_NEURONS)
        The gated spikes (from CTRL0).
    mem : Out(geometry.client("growth"))
    connect : Out(Connection()).array(2)
        The layer-4 winner of each side connected to layer 5 in CTRL6.
    n_live, t_live, l5_conn : Out(N_NEURONS), Out(N_TERMINALS), Out(N_L4)
    n_count, t_count, c_count : Out
        The live neurons, terminals and layer-5 connections (= their slots in use).
    map2, map3, cnt2, cnt3 : Out
        S.map2, S.map3 (the layer-2 / layer-3 neuron of each pair, -1 none), S.cnt2, S.cnt3.
    """

    def __init__(self, *, geometry: Geometry, n_live, t_live, t_fixed, term_infos):
        self._geo = geometry
        self._t_fixed = [int(k) for k in t_fixed]
        self._term_infos = [int(v) for v in term_infos]
        n_live0, t_live0 = [int(v) for v in n_live], [int(v) for v in t_live]
        super().__init__({
            "ctrl": In(schedule.CONTROL_CYCLES),
            "active": In(data.ArrayLayout(NID, T.N_CLUSTERS)), "spk_out": In(T.N_NEURONS),
            "mem": Out(geometry.client("growth")), "connect": Out(Connection()).array(2),
            "n_live": Out(T.N_NEURONS, init=bit_vector(n_live0)),
            "t_live": Out(T.N_TERMINALS, init=bit_vector(t_live0)),
            "l5_conn": Out(T.N_L4),
            "n_count": Out(range(N_SLOTS + 1), init=sum(n_live0)),
            "t_count": Out(range(T.N_TERMINALS + 1), init=len(self._t_fixed)),
            "c_count": Out(range(T.N_L4 + 1)),
            "map2": Out(data.ArrayLayout(signed(bits_for(T.N_L2 - 1) + 1), 2 * T.N_L2),
                        init=[-1] * (2 * T.N_L2)),
            "map3": Out(data.ArrayLayout(signed(bits_for(T.N_L3 - 1) + 1), 2 * T.N_L3),
                        init=[-1] * (2 * T.N_L3)),
            "cnt2": Out(data.ArrayLayout(bits_for(T.N_L2), 2)),
            "cnt3": Out(data.ArrayLayout(bits_for(T.N_L3), 2))})

    def elaborate(self, platform):
        m = Module()
        mem, ctrl = self.mem, self.ctrl
        P, lg = self._geo.lanes, self._geo.lane_bits
        active = self.active
        map2, map3, cnt2, cnt3 = self.map2, self.map3, self.cnt2, self.cnt3
        n_live, t_live, l5_conn = self.n_live, self.t_live, self.l5_conn
        t_count, n_count, c_count = self.t_count, self.n_count, self.c_count
        winner = [active[T.C_L4[side]] for side in range(2)]

        # growth (selforg.grow): one n_in write queued per grown neuron, written in CTRL1-6
        slots, grown, t_grown = [], [], []
        front, orient = active[T.C_FRONT], active[T.C_ORIENT]
        l1_sources = T.FRONT_NEURONS + T.SIDE_NEURONS[0] + T.SIDE_NEURONS[1]
        # a neuron's inputs are terminal slots: fixed terminals have fixed slots, a grown one the
        # slot it took (t_slot_of); the grown terminals take the next free slots, in queue order
        fixed_slot = {k: i for i, k in enumerate(self._t_fixed)}
        t_next = t_count
        for side in range(2):
            q = [dict(valid=Signal(name=f"grow_s{side}_{lay}_valid"),
                      n=Signal(NEURON_BITS, name=f"grow_s{side}_{lay}_n"),
                      in0=Signal(TID, name=f"grow_s{side}_{lay}_in0"),
                      in1=Signal(TID, name=f"grow_s{side}_{lay}_in1"),
                      slot=Signal(NEURON_BITS, name=f"grow_s{side}_{lay}_slot"))
                 for lay in ("l2", "l3", "l4")]
            slots += q
            # layer 2: a front / side pair active together for the first time
            sd = active[T.C_LEFT + side]
            c2 = cnt2[side]
            n_side = len(T.SIDE_NEURONS[side])
            pair = Signal(range(len(T.FRONT_NEURONS) * n_side), name=f"grow_s{side}_pair")
            m.d.comb += pair.eq(mul_const(front - T.FRONT_NEURONS[0], n_side)
                                + (sd - T.SIDE_NEURONS[side][0]))
            slot2 = pick([map2[side * T.N_L2 + p] for p in range(T.N_L2)], pair)
            grow2 = Signal(name=f"grow_s{side}_l2")
            m.d.comb += grow2.eq((front >= 0) & (sd >= 0) & (slot2 < 0) & (c2 < T.N_L2))
            # its inputs: the layer-2-class terminals of the L1 neurons (topology.l2_terminal_of)
            term_of = [fixed_slot[T.l2_terminal_of(n)] if n in l1_sources else 0
                       for n in range(T.N_L1)]
            # layer 3 (and its layer-4 neighbour): orientation + L2 neuron, first time
            l2 = active[T.C_L2[side]]
            c3 = cnt3[side]
            o_i = Signal(range(len(T.ORIENT_NEURONS)), name=f"grow_s{side}_orient")
            l2_i = Signal(range(T.N_L2), name=f"grow_s{side}_l2_index")
            m.d.comb += [o_i.eq(orient - T.ORIENT_NEURONS[0]), l2_i.eq(l2 - T.L2_BASE[side])]
            code = Signal(range(T.N_L3), name=f"grow_s{side}_code")
            m.d.comb += code.eq(mul_const(o_i, T.N_L2) + l2_i)
            slot3 = pick([map3[side * T.N_L3 + c] for c in range(T.N_L3)], code)
            grow3 = Signal(name=f"grow_s{side}_l3")
            m.d.comb += grow3.eq((orient >= 0) & (l2 >= 0) & (slot3 < 0) & (c3 < T.N_L3))
            grown += [grow2, grow3, grow3]
            # (t2_slot is t_next itself: a Signal copy of t_count would alias the register, and
            # the simulator's name for it would be the copy's)
            t2_slot = t_next
            t3_slot = Signal(TERM_BITS, name=f"grow_s{side}_t_l3_slot")
            m.d.comb += t3_slot.eq(t_next + grow2)
            t_next = t3_slot + grow3
            t_grown += [(grow2, T.T_L3_L2 + side * T.N_L2 + c2, t2_slot),
                        (grow3, T.T_L4 + side * T.N_L3 + c3, t3_slot)]
            orient_slot = rom(m, o_i, [fixed_slot[T.T_L3_ORIENT + o]
                                       for o in range(len(T.ORIENT_NEURONS))],
                              name=f"grow_s{side}_orient_slot", width=TERM_BITS)
            l2_port = mem.t_slot_of_rd[side]
            m.d.comb += l2_port.addr.eq(T.T_L3_L2 + side * T.N_L2 + l2_i)
            l2_slot = l2_port.data
            # the live bits of this side's layers (a bit written at a Value offset then decodes
            # only its layer's slice, not the whole vector)
            live2 = n_live[T.L2_BASE[side]:T.L2_BASE[side] + T.N_L2]
            live3 = n_live[T.L3_BASE[side]:T.L3_BASE[side] + T.N_L3]
            live4 = n_live[T.L4_BASE[side]:T.L4_BASE[side] + T.N_L3]
            t_base2, t_base3 = T.T_L3_L2 + side * T.N_L2, T.T_L4 + side * T.N_L3
            t_live2 = t_live[t_base2:t_base2 + T.N_L2]
            t_live3 = t_live[t_base3:t_base3 + T.N_L3]
            with m.If(ctrl[0]):
                m.d.sync += [q[0]["valid"].eq(grow2), q[1]["valid"].eq(grow3),
                             q[2]["valid"].eq(grow3)]
                with m.If(grow2):
                    m.d.sync += [slot2.eq(c2), c2.eq(c2 + 1),
                                 live2.bit_select(c2, 1).eq(1), t_live2.bit_select(c2, 1).eq(1),
                                 q[0]["n"].eq(T.L2_BASE[side] + c2),
                                 q[0]["in0"].eq(rom(m, front[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in0", width=TERM_BITS)),
                                 q[0]["in1"].eq(rom(m, sd[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in1", width=TERM_BITS))]
                with m.If(grow3):
                    m.d.sync += [slot3.eq(c3), c3.eq(c3 + 1),
                                 live3.bit_select(c3, 1).eq(1), live4.bit_select(c3, 1).eq(1),
                                 t_live3.bit_select(c3, 1).eq(1),
                                 q[1]["n"].eq(T.L3_BASE[side] + c3),
                                 q[1]["in0"].eq(orient_slot), q[1]["in1"].eq(l2_slot),
                                 q[2]["n"].eq(T.L4_BASE[side] + c3),
                                 q[2]["in0"].eq(t3_slot),
                                 q[2]["in1"].eq(fixed_slot[T.T_GATE + side])]
        # the grown neurons take the next free slots, in queue order
        nxt = n_count
        with m.If(ctrl[0]):
            for g, e in zip(grown, slots):
                m.d.sync += e["slot"].eq(nxt)
                nxt = nxt + g
            m.d.sync += n_count.eq(nxt)
        assert len(slots) <= schedule.CONTROL_CYCLES - 1
        for i, e in enumerate(slots):
            with m.If(ctrl[1 + i] & e["valid"]):
                for b in range(P):
                    with m.If(e["slot"][:lg] == b if lg else 1):
                        m.d.comb += [mem.nw_wr[b].addr.eq(e["slot"] >> lg),
                                     mem.nw_wr[b].data.eq(Cat(e["in0"], e["in1"], e["n"])),
                                     mem.nw_wr[b].en.eq(1)]
                m.d.comb += [mem.n_slot_of_wr.addr.eq(e["n"]),
                             mem.n_slot_of_wr.data.eq(e["slot"]), mem.n_slot_of_wr.en.eq(1)]
        tq = [dict(valid=Signal(name=f"grow_t{i}_valid"), k=Signal(TERM_BITS, name=f"grow_t{i}_k"),
                   slot=Signal(TERM_BITS, name=f"grow_t{i}_slot")) for i in range(len(t_grown))]
        with m.If(ctrl[0]):
            for (g, k, slot), e in zip(t_grown, tq):
                m.d.sync += [e["valid"].eq(g), e["k"].eq(k), e["slot"].eq(slot)]
            m.d.sync += t_count.eq(t_next)
        assert len(tq) <= schedule.CONTROL_CYCLES - 3     # CTRL5-6: connect_layer5
        # each new terminal's info word and slot-map entries: one write a cycle (tw_*), the
        # growth queue's in CTRL1-4, connect_layer5's in CTRL5-6
        tw_en = Signal(name="t_info_write")
        tw_slot = Signal(TERM_BITS, name="t_info_slot")
        tw_k = Signal(TERM_BITS, name="t_info_terminal")
        tw_info = rom(m, tw_k, self._term_infos, name="t_info_rom",
                      width=self._geo.widths["ti"])
        for b in range(P):
            with m.If(tw_en & (tw_slot[:lg] == b if lg else 1)):
                m.d.comb += [mem.ti_wr[b].addr.eq(tw_slot >> lg), mem.ti_wr[b].data.eq(tw_info),
                             mem.ti_wr[b].en.eq(1)]
        m.d.comb += [mem.t_slot_wr.addr.eq(tw_slot), mem.t_slot_wr.data.eq(tw_k),
                     mem.t_slot_wr.en.eq(tw_en), mem.t_slot_of_wr.addr.eq(tw_k),
                     mem.t_slot_of_wr.data.eq(tw_slot), mem.t_slot_of_wr.en.eq(tw_en)]
        for i, e in enumerate(tq):
            with m.If(ctrl[1 + i] & e["valid"]):
                m.d.comb += [tw_en.eq(1), tw_slot.eq(e["slot"]), tw_k.eq(e["k"])]

        # connect_layer5: a layer-4 winner that fires (gated) and is not yet connected
        conn = []
        for side in range(2):
            n = winner[side]
            j = layer4_offset(m, n, f"connect_j_{side}")
            ok = Signal(name=f"connect_ok_{side}")
            m.d.comb += ok.eq(fires(n, self.spk_out) & ~l5_conn.bit_select(j, 1))
            conn.append((ok, j))
            m.d.comb += [self.connect[side].ok.eq(ok), self.connect[side].j.eq(j)]
        # the new connections (both sides at once) take the next connection and terminal slots
        # (their ASE words hold ase_init since the INIT sweep). Their slot-map entries are
        # written one connection a cycle (cw): side 0's in CTRL5, side 1's in CTRL6 (what decides
        # them, the winners, spk_out, l5_conn and the counts, is the same in both: only CTRL0
        # and CTRL6 change it), the registers in CTRL6
        cw = dict(en=Signal(name="connect_write"), j=Signal(J_BITS, name="connect_write_j"),
                  l=Signal(J_BITS, name="connect_write_slot"),
                  t=Signal(TERM_BITS, name="connect_write_terminal_slot"))
        t_nxt, c_nxt = t_count, c_count
        for side, (ok, j) in enumerate(conn):
            with m.If(ctrl[5 + side]):
                m.d.comb += [cw["en"].eq(ok), cw["j"].eq(j), cw["l"].eq(c_nxt), cw["t"].eq(t_nxt)]
            t_nxt, c_nxt = t_nxt + ok, c_nxt + ok
        with m.If(cw["en"]):
            m.d.comb += [tw_en.eq(1), tw_slot.eq(cw["t"]), tw_k.eq(T.T_L5 + cw["j"])]
        for req, addr, value in ((mem.c_slot_wr, cw["l"], cw["j"]),
                                 (mem.c_terminal_slot_wr, cw["l"], cw["t"]),
                                 (mem.connection_slot_of_wr, cw["j"], cw["l"])):
            m.d.comb += [req.addr.eq(addr), req.data.eq(value), req.en.eq(cw["en"])]
        with m.If(ctrl[6]):
            for ok, j in conn:
                with m.If(ok):
                    m.d.sync += [l5_conn.bit_select(j, 1).eq(1),
                                 t_live[T.T_L5:T.T_L5 + T.N_L4].bit_select(j, 1).eq(1)]
            m.d.sync += [t_count.eq(t_nxt), c_count.eq(c_nxt)]
        return m
