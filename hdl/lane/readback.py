"""The readback port: any state variable by ``region << index_bits | index``
(`hdl.controller.REGIONS`), two cycles after its address, while the controller is idle.

Cycle 1: the registered address selects a register (into ``rb_register_q``) or addresses the
memories (the terminal and neuron regions through the slot maps: the slot of a terminal or
neuron; the ASE word of (j, m) is item 3 l + m of j's connection slot l); cycle 2: the memory
data or the register. A memory word of an item that is not live reads as its rest value."""

from __future__ import annotations

from amaranth.hdl import Array, Const, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import ASE_BITS, ONE

from ..consts import rom
from ..synapse import U_BITS, X_BITS, Y_BITS
from .common import (J_BITS, N_L1_CLUSTERS, N_MOVES, NEURON_BITS, TERM_BITS, TID, bit_at,
                     fields, mul_const, pick)
from .memories import Geometry

__all__ = ["Readback"]


class Readback(wiring.Component):
    """Every state variable through one read port.

    Parameters
    ----------
    fixed : FixedParams
    geometry : Geometry
        The memories: the client ``readback``.
    regions : dict
        Region name -> `hdl.controller.Region` (its number).
    index_bits, region_bits, width : int
        The address fields and the width of ``rb_data``.
    td : hdl.controller.TdRanges
        r_bits, v_bits (the packed r_prev / v_prev words).
    tables : dict
        `model.topology.static_tables()`: t_src, t_cls, n_cls (ROMs).
    orders : sequence of int
        The movement orders (a ROM).
    hold : tuple of str
        The variants' state H the controller holds (``winner``, ``regime``, ``ticks``, ``out``,
        ``value``: `hdl.lane.episode.Episode`'s ``hold_*``), () for none.
    ep_fields : int
        The length of the ``ep`` region.
    shapes : dict
        The shape of each state register it reads (the members below).

    Members
    -------
    rb_addr : In(region_bits + index_bits)
    idle : In(1)
        The memories are the readback's (the passes and control steps are not running).
    phase, t_live, n_live, spk_out, active, map2, map3, cnt2, cnt3, l5_conn, complete, epoch,
    cut, clock, ep_run, ep_j, ep_m, ep_t, ep_chg, ep_l1, motor_latch, motor_win, motor_fired,
    hold_* : In
        The state registers (their blocks' members of the same names).
    mem : Out(geometry.client("readback"))
    rb_data : Out(width)
    """

    def __init__(self, *, fixed, geometry: Geometry, regions, index_bits: int, region_bits: int,
                 width: int, td, tables, orders, hold, ep_fields: int, shapes):
        self._fixed = fixed
        self._geo = geometry
        self._regions = regions
        self._index_bits = index_bits
        self._width = width
        self._td = td
        self._tables = tables
        self._orders = tuple(int(o) for o in orders)
        self._hold = tuple(hold)
        self._ep_fields = ep_fields
        members = {"rb_addr": In(region_bits + index_bits), "idle": In(1),
                   "mem": Out(geometry.client("readback")), "rb_data": Out(width)}
        members.update({name: In(shape) for name, shape in shapes.items()})
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        mem, R = self.mem, self._regions
        P, lg = self._geo.lanes, self._geo.lane_bits
        w = self._width
        tb = self._tables
        rb_addr_q = Signal.like(self.rb_addr, name="rb_addr_q")
        m.d.sync += rb_addr_q.eq(self.rb_addr)
        rb_index = rb_addr_q[:self._index_bits]
        rb_region = rb_addr_q[self._index_bits:]
        region_q = Signal(len(rb_region), name="rb_region_q")
        index_q = Signal(self._index_bits, name="rb_index_q")
        reg_q = Signal(w, name="rb_register_q")
        mem_q = Signal(name="rb_from_memory_q")
        m.d.sync += [region_q.eq(rb_region), index_q.eq(rb_index)]
        j = rb_index >> 2
        mv = rb_index[:2]
        epoch_at = Array(Array(self.epoch[jj][k] for k in range(N_MOVES)) for jj in range(T.N_L4))
        cut_at = Array(Array(self.cut[jj][k] for k in range(N_MOVES)) for jj in range(T.N_L4))

        # slots of the addressed terminal / neuron
        k = rb_index[:TERM_BITS]
        n = Signal(NEURON_BITS, name="rb_neuron")
        m.d.comb += n.eq(Mux(rb_region == R["n_in"].number, rb_index >> 1, rb_index))
        ts_port, ns_port = mem.t_slot_of_rd[0], mem.n_slot_of_rd[0]
        ts = Signal(TERM_BITS, name="rb_t_slot")
        ns = Signal(NEURON_BITS, name="rb_n_slot")
        m.d.comb += [ts_port.addr.eq(k), ns_port.addr.eq(n), ts.eq(ts_port.data),
                     ns.eq(ns_port.data)]
        t_bank_q = Signal(max(lg, 1), name="rb_t_bank_q")
        n_bank_q = Signal(max(lg, 1), name="rb_n_bank_q")
        m.d.sync += [t_bank_q.eq(ts[:lg] if lg else 0), n_bank_q.eq(ns[:lg] if lg else 0)]
        # the ASE word of (j, m): item 3 l + m of j's connection slot l
        l_port = mem.connection_slot_of_rd[0]
        m.d.comb += l_port.addr.eq(j[:J_BITS])
        a_item = Signal(range(4 * T.N_L4), name="rb_ase_item")
        m.d.comb += a_item.eq(mul_const(l_port.data, N_MOVES) + mv)
        a_bank_q = Signal(max(lg, 1), name="rb_ase_bank_q")
        m.d.sync += a_bank_q.eq(a_item[:lg] if lg else 0)
        with m.If(self.idle):
            for b in range(P):
                reqs = [(mem.ase_rd[b], a_item)] + [
                    (getattr(mem, f"{name}_rd")[b], ts) for name in ("tx", "ty", "tu")] + [
                    (getattr(mem, f"{name}_rd")[b], ns) for name in ("nv", "nref", "act", "nw")]
                for req, slot in reqs:
                    m.d.comb += [req.en.eq(1), req.addr.eq(slot >> lg)]
        for req in (mem.r_prev_rd, mem.v_prev_rd):
            m.d.comb += [req.en.eq(1), req.addr.eq(rb_index >> 2)]
        t_live_k = bit_at(self.t_live, k)
        n_mem = bit_at(self.n_live, n)

        reg_sources = {
            "rec_phase": pick([self.phase[i] for i in range(len(T.RECEPTORS))], rb_index),
            "tx": Const(ONE, X_BITS), "tu": Const(0, U_BITS),
            "ty": Const(0, Y_BITS),
            "t_live": t_live_k,
            "t_src": rom(m, rb_index, [int(v) & 0xFF for v in tb["t_src"]], name="rb_t_src",
                         width=TID.width).as_signed(),
            "t_cls": rom(m, rb_index, [int(v) for v in tb["t_cls"]], name="rb_t_cls"),
            "nv": Const(0), "nref": Const(0), "act": Const(0),
            "n_in": Const(-1, TID),
            "n_live": bit_at(self.n_live, rb_index),
            "n_cls": rom(m, rb_index, [int(v) for v in tb["n_cls"]], name="rb_n_cls"),
            "spk_out": bit_at(self.spk_out, rb_index),
            "active": pick([self.active[i] for i in range(T.N_CLUSTERS)], rb_index),
            "map2": pick([self.map2[i] for i in range(2 * T.N_L2)], rb_index),
            "cnt2": pick([self.cnt2[i] for i in range(2)], rb_index),
            "map3": pick([self.map3[i] for i in range(2 * T.N_L3)], rb_index),
            "cnt3": pick([self.cnt3[i] for i in range(2)], rb_index),
            "l5_conn": self.l5_conn.bit_select(rb_index, 1),
            "complete": self.complete.bit_select(rb_index, 1),
            "order": rom(m, rb_index, list(self._orders), name="rb_order"),
            "ase": Const(0, ASE_BITS),
            "epoch": epoch_at[j][mv], "cut": cut_at[j][mv],
            "clock": self.clock,
        }
        from_mem = {"tx": t_live_k, "ty": t_live_k, "tu": t_live_k,
                    "ase": self.l5_conn.bit_select(j, 1) & (mv < N_MOVES),
                    "nv": n_mem, "nref": n_mem, "act": n_mem, "n_in": n_mem,
                    "r_prev": 1, "v_prev": 1}
        ep_vals = [self.ep_run, self.ep_j, self.ep_m, self.ep_t, self.ep_chg] + [
            self.ep_l1[i] for i in range(N_L1_CLUSTERS)]
        assert len(ep_vals) == self._ep_fields
        motor_vals = [self.motor_latch, self.motor_win, self.motor_fired]
        m.d.sync += mem_q.eq(0)
        with m.Switch(rb_region):
            for name in list(reg_sources) + [k for k in from_mem if k not in reg_sources]:
                with m.Case(R[name].number):
                    if name in reg_sources:
                        m.d.sync += reg_q.eq(reg_sources[name])
                    if name in from_mem:
                        m.d.sync += mem_q.eq(from_mem[name])
            with m.Case(R["ep"].number):
                with m.Switch(rb_index):
                    for i, v in enumerate(ep_vals):
                        with m.Case(i):
                            m.d.sync += reg_q.eq(v)
            with m.Case(R["motor"].number):
                with m.Switch(rb_index):
                    for i, v in enumerate(motor_vals):
                        with m.Case(i):
                            m.d.sync += reg_q.eq(v)
            if self._hold:
                regime = Signal(signed(3), name="rb_hold_regime")     # turn_regime: -1, 0, 1
                m.d.comb += regime.eq(self.hold_regime - 1)
                hold_vals = [self.hold_winner[0], self.hold_winner[1]] + [
                    self.hold_ticks[i] if "ticks" in self._hold else 0 for i in range(2)] + [
                    regime, self.hold_out if "out" in self._hold else 0,
                    self.hold_value if "value" in self._hold else 0]
                with m.Case(R["hold"].number):
                    with m.Switch(rb_index):
                        for i, v in enumerate(hold_vals):
                            with m.Case(i):
                                m.d.sync += reg_q.eq(v)

        def banked(name, bank_q):
            return Array(getattr(mem, f"{name}_rd")[b].data for b in range(P))[bank_q]
        nw = banked("nw", n_bank_q)
        in_slot = nw.word_select(index_q[0], TID.width).as_signed()     # a terminal slot or -1
        in_port = mem.t_slot_rd[0]
        m.d.comb += in_port.addr.eq(in_slot[:TERM_BITS])
        r_bits, v_bits = self._td.r_bits, self._td.v_bits
        mem_sources = {
            "tx": banked("tx", t_bank_q), "ty": banked("ty", t_bank_q),
            "tu": banked("tu", t_bank_q), "ase": banked("ase", a_bank_q),
            "nv": banked("nv", n_bank_q), "nref": banked("nref", n_bank_q),
            "act": banked("act", n_bank_q),
            "n_in": Mux(in_slot < 0, Const(-1, TID), in_port.data),
            "r_prev": pick(fields(mem.r_prev_rd.data, r_bits, N_MOVES), index_q[:2]),
            "v_prev": pick(fields(mem.v_prev_rd.data, v_bits, N_MOVES), index_q[:2]).as_signed(),
        }
        m.d.comb += self.rb_data.eq(reg_q)
        with m.If(mem_q):
            with m.Switch(region_q):
                for name, src in mem_sources.items():
                    with m.Case(R[name].number):
                        m.d.comb += self.rb_data.eq(src)
        return m
