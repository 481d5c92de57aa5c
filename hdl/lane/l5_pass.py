"""The layer-5 pass: for each layer-5 connection (in connection-slot order) and each movement m,
y of its layer-5 terminal x ASE (`hdl.neuron.Layer5Input`, `model.golden.neuron.input_l5`),
summed into I_m if the connection transmits (`model.blocks.learning.transmit_mask`, from the
episode state at the start of the tick).

Lane i of group g takes item g P + i = 3 (base + d) + m' of connection slot base + d (the
sequencer steps ``base`` and ``move``: item g P = 3 base + move)."""

from __future__ import annotations

from amaranth.hdl import Array, Cat, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import ASE_BITS, FixedParams

from ..consts import bits_for, check_fixed
from ..neuron import Layer5Input, input_bound
from ..synapse import Y_BITS
from .common import J_BITS, M_BITS, N_MOVES
from .memories import Geometry, y_read

__all__ = ["L5Pass"]


class L5Pass(wiring.Component):
    """The layer-5 input currents of one tick.

    Parameters
    ----------
    fixed : FixedParams
    geometry : Geometry
        The memories: the client ``l5`` (ASE banks, y readers 2 i, the connection slot maps).
    group_shape, base_shape : shapes of the sequencer's ``group`` and ``l5_base``

    Members
    -------
    start : In(1)
        The tick request: the sums restart from 0.
    issue : In(1)
        A group is issued this cycle.
    group, base, move : In
        The group, its first item's connection slot and movement.
    connections : In(range(N_L4 + 1))
        The layer-5 connections at the start of the tick.
    cut, complete, ep_run, ep_j, ep_m : In
        The episode state at the start of the tick (the transmit mask).
    mem : Out(geometry.client("l5"))
    current : Out(input_bound bits).array(3)
        I_forward, I_left, I_right (complete L5_DRAIN cycles after the last group).
    """

    def __init__(self, *, fixed: FixedParams, geometry: Geometry, group_shape, base_shape):
        self._fixed = fx = check_fixed(fixed)
        self._geo = geometry
        self.current_bits = cur_bits = bits_for(input_bound(fx))
        super().__init__({
            "start": In(1), "issue": In(1), "group": In(group_shape), "base": In(base_shape),
            "move": In(M_BITS), "connections": In(range(T.N_L4 + 1)),
            "cut": In(data.ArrayLayout(data.ArrayLayout(1, N_MOVES), T.N_L4)),
            "complete": In(T.N_L4), "ep_run": In(1), "ep_j": In(J_BITS), "ep_m": In(M_BITS),
            "mem": Out(geometry.client("l5")), "current": Out(cur_bits).array(N_MOVES)})

    def elaborate(self, platform):
        m = Module()
        fx, mem = self._fixed, self.mem
        P = self._geo.lanes
        l5in = [Layer5Input(fixed=fx) for _ in range(P)]
        for i in range(P):
            m.submodules[f"l5in_{i}"] = l5in[i]
        acc = list(self.current)
        with m.If(self.start):
            m.d.sync += [a.eq(0) for a in acc]
        cut_at = Array(Array(self.cut[j][k] for k in range(N_MOVES)) for j in range(T.N_L4))
        l5_base, l5_mv, grp = self.base, self.move, self.group
        ep_run, ep_j, ep_m = self.ep_run, self.ep_j, self.ep_m
        sums = [[] for _ in range(N_MOVES)]
        for i in range(P):
            dl = Signal(range(P // N_MOVES + 2), name=f"l5_{i}_offset")
            mv = Signal(M_BITS, name=f"l5_{i}_m")
            with m.Switch(l5_mv):
                for b in range(N_MOVES):
                    with m.Case(b):
                        m.d.comb += [dl.eq((b + i) // N_MOVES), mv.eq((b + i) % N_MOVES)]
            cs = Signal.like(l5_base, name=f"l5_{i}_slot")
            m.d.comb += cs.eq(l5_base + dl)
            j = Signal(J_BITS, name=f"l5_{i}_j")
            j_port = mem.c_slot_rd[i]
            t_port = mem.c_terminal_slot_rd[i]
            m.d.comb += [j_port.addr.eq(cs[:J_BITS]), t_port.addr.eq(cs[:J_BITS]),
                         j.eq(j_port.data)]
            # transmit mask from the start-of-tick state (learning.transmit_mask)
            tmask = Signal(name=f"l5_{i}_transmit")
            m.d.comb += tmask.eq(~cut_at[j][mv] & (self.complete.bit_select(j, 1)
                                                   | (ep_run & (ep_j == j) & (ep_m == mv))))
            s1 = dict(valid=Signal(name=f"l5_{i}_s1_valid"), y=Signal(Y_BITS, name=f"l5_{i}_s1_y"),
                      ase=Signal(ASE_BITS, name=f"l5_{i}_s1_ase"),
                      m=Signal(M_BITS, name=f"l5_{i}_s1_m"), mask=Signal(name=f"l5_{i}_s1_mask"))
            # y of the connection's layer-5 terminal (reader 2 i), ASE of item g P + i (bank i)
            m.d.comb += s1["y"].eq(y_read(m, mem.y_rd[i], t_port.data, self.issue, P,
                                          name=f"y{2 * i}_bank_q"))
            with m.If(self.issue):
                m.d.comb += [mem.ase_rd[i].en.eq(1), mem.ase_rd[i].addr.eq(grp)]
            m.d.comb += s1["ase"].eq(mem.ase_rd[i].data)
            m.d.sync += [s1["valid"].eq(self.issue & (cs < self.connections)), s1["m"].eq(mv),
                         s1["mask"].eq(tmask)]
            tags = [dict(m=s1["m"], mask=s1["mask"])]
            for st in range(Layer5Input.LATENCY):
                t = dict(m=Signal(M_BITS, name=f"l5_{i}_s{st + 2}_m"),
                         mask=Signal(name=f"l5_{i}_s{st + 2}_mask"))
                m.d.sync += [t[k].eq(tags[-1][k]) for k in t]
                tags.append(t)
            m.d.comb += [l5in[i].i_valid.eq(s1["valid"]), l5in[i].i_y.eq(s1["y"]),
                         l5in[i].i_ase.eq(s1["ase"])]
            last = tags[-1]
            for k in range(N_MOVES):
                sums[k].append(Mux(l5in[i].o_valid & last["mask"] & (last["m"] == k),
                                   l5in[i].o_current, 0))
        any_l5 = Cat(*[u.o_valid for u in l5in]).any()
        for k in range(N_MOVES):
            total = acc[k]
            for v in sums[k]:
                total = total + v
            with m.If(any_l5):
                m.d.sync += acc[k].eq(total)
        return m
