"""The neuron pass: for each live neuron (slot order, the three layer-5 neurons first), slot word
(the two input terminals) -> two y reads -> input current (own class y << 4, `GateInput`, or
I_m of the layer-5 pass) -> `MembraneUnit` -> v, refractory, trace
(`model.blocks.activity.update_trace`) written back; the raw spike into ``spk``; each trace
to the activity detector (`hdl.lane.activity.Activity`).

Lane i, group g: slot g P + i (bank i, address g). s1 slot word; s2 y; s2..s4 GateInput; s3
v/ref/act read; s4..s7 MembraneUnit; s7 write-back, spike, argmax candidate. The layer-5
neurons are slots 0-2: their input sums are complete L5_DRAIN cycles after the last layer-5
group, before the membrane stage of the first neuron group."""

from __future__ import annotations

from amaranth.hdl import Array, Cat, Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams

from ..consts import bits_for, check_fixed, class_column, rom
from ..neuron import GateInput, MembraneUnit, input_bound, input_from_y
from ..synapse import Y_BITS
from .activity import Candidate
from .common import CLUSTER_BITS, M_BITS, N_MOVES, NEURON_BITS, NO_CLUSTER, TID
from .memories import Geometry, y_read

__all__ = ["NeuronPass"]


class NeuronPass(wiring.Component):
    """The membranes of one tick.

    Parameters
    ----------
    fixed : FixedParams
    geometry : Geometry
        The memories: the client ``neuron`` (slot words, v, refractory, trace, y readers).
    group_shape : the sequencer's ``group`` shape
    tables : dict
        `model.topology.static_tables()`: n_cls, n_cluster (ROMs).

    Members
    -------
    start : In(1)
        The tick request: ``spk`` cleared.
    issue, group : In(1), In(group_shape)
        A group is issued this cycle.
    neurons : In(range(N_NEURONS + 1))
        The live neurons at the start of the tick.
    current : In(input_bound bits).array(3)
        The layer-5 neurons' input sums (`hdl.lane.l5_pass.L5Pass`).
    mem : Out(geometry.client("neuron"))
    candidates : Out(Candidate(act_bits)).array(P)
        Each lane's write-back of the cycle (a neuron of a cluster).
    spk : Out(N_NEURONS)
        The tick's raw spikes.
    """

    def __init__(self, *, fixed: FixedParams, geometry: Geometry, group_shape, tables):
        self._fixed = fx = check_fixed(fixed)
        self._geo = geometry
        self._tables = tables
        self.act_bits = bits_for(fx.act_max)
        cur_bits = bits_for(input_bound(fx))
        super().__init__({
            "start": In(1), "issue": In(1), "group": In(group_shape),
            "neurons": In(range(T.N_NEURONS + 1)), "current": In(cur_bits).array(N_MOVES),
            "mem": Out(geometry.client("neuron")),
            "candidates": Out(Candidate(self.act_bits)).array(geometry.lanes),
            "spk": Out(T.N_NEURONS)})

    def elaborate(self, platform):
        m = Module()
        fx, mem, tb = self._fixed, self.mem, self._tables
        P, lg = self._geo.lanes, self._geo.lane_bits
        act_bits = self.act_bits
        cur_bits = bits_for(input_bound(fx))
        cls_bits = bits_for(len(class_column(fx, "theta")) - 1)
        n_abits = bits_for(self._geo.depths["nv"] - 1)
        n_cls = [int(v) for v in tb["n_cls"]]
        n_cluster = [int(c) if c >= 0 else NO_CLUSTER for c in tb["n_cluster"]]
        grp, spk = self.group, self.spk
        acc = list(self.current)
        with m.If(self.start):
            m.d.sync += spk.eq(0)
        units = [MembraneUnit(fixed=fx, current_width=cur_bits,
                              tag_width=NEURON_BITS + act_bits + n_abits) for _ in range(P)]
        gate = [GateInput(fixed=fx) for _ in range(P)]
        for i in range(P):
            m.submodules[f"membrane_{i}"] = units[i]
            m.submodules[f"gate_{i}"] = gate[i]
        for i in range(P):
            unit = units[i]
            pos = Signal(range(T.N_NEURONS + P), name=f"n_{i}_s0_pos")
            m.d.comb += pos.eq(Cat(Const(i, lg), grp) if lg else grp)
            ns = [dict(valid=Signal(name=f"n_{i}_s{st}_valid"),
                       g=Signal(n_abits, name=f"n_{i}_s{st}_g")) for st in range(5)]
            m.d.sync += [ns[1]["valid"].eq(self.issue & (pos < self.neurons)), ns[1]["g"].eq(grp)]
            for a, b in zip(ns[1:], ns[2:]):
                m.d.sync += [b[k].eq(a[k]) for k in a]
            word = mem.nw_rd[i].data
            in0 = Signal(TID, name=f"n_{i}_s1_in0")
            in1 = Signal(TID, name=f"n_{i}_s1_in1")
            n1 = Signal(NEURON_BITS, name=f"n_{i}_s1_n")
            m.d.comb += [in0.eq(word[:TID.width]), in1.eq(word[TID.width:2 * TID.width]),
                         n1.eq(word[2 * TID.width:])]
            n_s = [n1]
            for st in range(2, 5):
                v = Signal(NEURON_BITS, name=f"n_{i}_s{st}_n")
                m.d.sync += v.eq(n_s[-1])
                n_s.append(v)
            has1 = Signal(name=f"n_{i}_s2_has1")
            y0 = Signal(Y_BITS, name=f"n_{i}_s2_y0")
            y1 = Signal(Y_BITS, name=f"n_{i}_s2_y1")
            # the inputs are terminal slots (-1: none); y of reader 2 i and 2 i + 1
            m.d.sync += has1.eq(in1 >= 0)
            m.d.comb += [y0.eq(y_read(m, mem.y_rd[2 * i], Mux(in0 >= 0, in0, 0), ns[1]["valid"],
                                      P, name=f"y{2 * i}_bank_q")),
                         y1.eq(y_read(m, mem.y_rd[2 * i + 1], Mux(in1 >= 0, in1, 0),
                                      ns[1]["valid"], P, name=f"y{2 * i + 1}_bank_q"))]
            own3 = Signal(Y_BITS + 5, name=f"n_{i}_s3_own")             # two own-class inputs
            y0s3 = Signal(Y_BITS + 4, name=f"n_{i}_s3_y0")
            m.d.sync += [own3.eq(input_from_y(y0) + Mux(has1, input_from_y(y1), 0)),
                         y0s3.eq(input_from_y(y0))]
            own4 = Signal.like(own3, name=f"n_{i}_s4_own")
            y0s4 = Signal.like(y0s3, name=f"n_{i}_s4_y0")
            m.d.sync += [own4.eq(own3), y0s4.eq(y0s3)]
            m.d.comb += [gate[i].i_valid.eq(ns[2]["valid"]), gate[i].i_y.eq(y1)]
            n4 = n_s[3]
            s4 = ns[4]
            current = Signal(cur_bits, name=f"n_{i}_s4_current")
            with m.If(n4 >= T.L5_BASE):
                m.d.comb += current.eq(Array(acc)[(n4 - T.L5_BASE)[:M_BITS]])
            with m.Elif(n4 >= T.L4_BASE[0]):
                m.d.comb += current.eq(y0s4 + gate[i].o_current)
            with m.Else():
                m.d.comb += current.eq(own4)
            with m.If(self.issue):
                m.d.comb += [mem.nw_rd[i].en.eq(1), mem.nw_rd[i].addr.eq(grp)]
            with m.If(ns[3]["valid"]):
                for name in ("nv", "nref", "act"):
                    req = getattr(mem, f"{name}_rd")[i]
                    m.d.comb += [req.en.eq(1), req.addr.eq(ns[3]["g"])]
            m.d.comb += [unit.i_valid.eq(s4["valid"]), unit.i_v.eq(mem.nv_rd[i].data),
                         unit.i_ref.eq(mem.nref_rd[i].data), unit.i_current.eq(current),
                         unit.i_cls.eq(rom(m, n4, n_cls, name=f"n_{i}_s4_cls", width=cls_bits)),
                         unit.i_tag.eq(Cat(n4, mem.act_rd[i].data, s4["g"]))]
            # write-back, trace (activity.update_trace), raw spike
            tag = unit.o_tag
            n7 = tag[:NEURON_BITS]
            a_old = tag[NEURON_BITS:NEURON_BITS + act_bits]
            g7 = tag[NEURON_BITS + act_bits:]
            a_dec = Signal(act_bits, name=f"n_{i}_s7_decayed")
            m.d.comb += a_dec.eq(a_old - ((a_old + (1 << fx.act_shift) - 1) >> fx.act_shift))
            a_inc = Signal(act_bits + 1, name=f"n_{i}_s7_inc")
            m.d.comb += a_inc.eq(a_dec + fx.act_inc)
            a_new = Signal(act_bits, name=f"n_{i}_s7_trace")
            m.d.comb += a_new.eq(Mux(unit.o_fired, Mux(a_inc > fx.act_max, fx.act_max, a_inc),
                                     a_dec))
            for name, value in (("nv", unit.o_v), ("nref", unit.o_ref), ("act", a_new)):
                req = getattr(mem, f"{name}_wr")[i]
                m.d.comb += [req.data.eq(value), req.addr.eq(g7), req.en.eq(unit.o_valid)]
            with m.If(unit.o_valid & unit.o_fired):
                m.d.sync += spk.bit_select(n7, 1).eq(1)
            c7 = rom(m, n7, n_cluster, name=f"n_{i}_s7_cluster", width=CLUSTER_BITS)
            cand = self.candidates[i]
            m.d.comb += [cand.valid.eq(unit.o_valid & (c7 != NO_CLUSTER)), cand.cluster.eq(c7),
                         cand.trace.eq(a_new), cand.neuron.eq(n7)]
        return m
