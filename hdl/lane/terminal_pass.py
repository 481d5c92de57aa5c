"""The terminal pass: for each live terminal (slot order), x, y, U and its spike ->
`hdl.synapse.SynapseUnit` (`model.golden.synapse.step`) -> back (y into every copy of its bank).

Lane i, group g: slot g P + i (bank i, address g); the spike is the receptor spike of this tick
(the terminal info word's source is a receptor) or last tick's gated spike of the source neuron
(``spk_out`` as it was at the tick request: the kernel's "state at the start of the tick")."""

from __future__ import annotations

from amaranth.hdl import Cat, Const, Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams

from ..consts import bits_for, check_fixed
from ..synapse import SynapseUnit
from .common import NEURON_BITS, bit_at
from .memories import Geometry

__all__ = ["TerminalPass"]


class TerminalPass(wiring.Component):
    """The synapse terminals of one tick.

    Parameters
    ----------
    fixed : FixedParams
    geometry : Geometry
        The memories: the client ``terminal`` (x, y, U, info words; y's copies).
    group_shape : the sequencer's ``group`` shape

    Members
    -------
    start : In(1)
        The tick request: ``spk_out`` latched (into ``spk_prev``).
    spk_out : In(N_NEURONS)
        The gated spikes (`hdl.lane.activity.Activity`).
    receptor_spikes : In(5)
        The receptors' spikes of this tick (`hdl.receptors.ReceptorBank`).
    issue, group : In(1), In(group_shape)
        A group is issued this cycle.
    terminals : In(range(N_TERMINALS + 1))
        The live terminals at the start of the tick.
    mem : Out(geometry.client("terminal"))
    """

    def __init__(self, *, fixed: FixedParams, geometry: Geometry, group_shape):
        self._fixed = check_fixed(fixed)
        self._geo = geometry
        super().__init__({
            "start": In(1), "spk_out": In(T.N_NEURONS), "receptor_spikes": In(len(T.RECEPTORS)),
            "issue": In(1), "group": In(group_shape), "terminals": In(range(T.N_TERMINALS + 1)),
            "mem": Out(geometry.client("terminal"))})

    def elaborate(self, platform):
        m = Module()
        fx, mem = self._fixed, self.mem
        P, lg = self._geo.lanes, self._geo.lane_bits
        t_abits = bits_for(self._geo.depths["tx"] - 1)
        grp = self.group
        spk_prev = Signal(T.N_NEURONS, name="spk_prev")     # spk_out at the start of the tick
        with m.If(self.start):
            m.d.sync += spk_prev.eq(self.spk_out)
        syn = [SynapseUnit(fixed=fx, tag_width=t_abits) for _ in range(P)]
        for i in range(P):
            m.submodules[f"synapse_{i}"] = syn[i]
        rec_bits = bits_for(len(T.RECEPTORS) - 1)
        for i in range(P):
            pos = Signal(range(T.N_TERMINALS + P), name=f"t_{i}_s0_slot")
            m.d.comb += pos.eq(Cat(Const(i, lg), grp) if lg else grp)
            ts1 = dict(valid=Signal(name=f"t_{i}_s1_valid"), g=Signal(t_abits, name=f"t_{i}_s1_g"))
            m.d.sync += [ts1["valid"].eq(self.issue & (pos < self.terminals)), ts1["g"].eq(grp)]
            info = mem.ti_rd[i].data
            src = info[1:1 + NEURON_BITS]
            sp1 = Signal(name=f"t_{i}_s1_spike")
            m.d.comb += sp1.eq(Mux(info[0], self.receptor_spikes.bit_select(src[:rec_bits], 1),
                                   bit_at(spk_prev, src)))
            ts1.update(sp=sp1, cls=info[1 + NEURON_BITS:])
            m.d.comb += [syn[i].i_valid.eq(ts1["valid"]), syn[i].i_x.eq(mem.tx_rd[i].data),
                         syn[i].i_y.eq(mem.ty_rd[i].data), syn[i].i_u.eq(mem.tu_rd[i].data),
                         syn[i].i_sp.eq(ts1["sp"]), syn[i].i_cls.eq(ts1["cls"]),
                         syn[i].i_tag.eq(ts1["g"])]
            with m.If(self.issue):
                for name in ("tx", "ty", "tu", "ti"):
                    req = getattr(mem, f"{name}_rd")[i]
                    m.d.comb += [req.en.eq(1), req.addr.eq(grp)]
            for req, value in ((mem.tx_wr[i], syn[i].o_x), (mem.ty_wr[i], syn[i].o_y),
                               (mem.tu_wr[i], syn[i].o_u), (mem.y_wr[i], syn[i].o_y)):
                m.d.comb += [req.addr.eq(syn[i].o_tag), req.data.eq(value),
                             req.en.eq(syn[i].o_valid)]
        return m
