"""The turn reward's distance regime, the regime a starting episode scores against and the one a
turn epoch is scored in: `model.blocks.receptors.turn_regime`, `model.blocks.learning.
layer1_regime` (C.regime_from_layer1) and `model.blocks.learning.step`'s choice of the latched
regime (C.regime_from_start). Combinational; every regime is coded + 1 (0 too close, 1 at the
target distance, 2 too far)."""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams

from ..consts import bits_for, check_fixed
from .common import N_L1_CLUSTERS, NID

__all__ = ["TurnRegime"]


class TurnRegime(wiring.Component):
    """The turn regimes of one tick.

    Parameters
    ----------
    fixed : FixedParams
        turn_near_mm, turn_far_mm, d_max_mm, regime_from_layer1, regime_from_start.

    Members
    -------
    d_left, d_front, d_right : In(bits_for(d_max_mm))
        The tick's frame (clamped).
    follow : In(1)
    l1 : In(ArrayLayout(NID, 4))
        The active neurons of the layer-1 clusters (front, left, right, orient); only with
        regime_from_layer1.
    ran, latched : In(1), In(2)
        An episode runs at the start of the tick, and the regime latched at its start; only with
        regime_from_start.
    regime : Out(2)
        `turn_regime` + 1: min(d_front, follow-side distance) below turn_near_mm 0, above
        turn_far_mm 2, else 1.
    regime_now : Out(2)
        The regime a starting episode latches: `layer1_regime` + 1 with regime_from_layer1, else
        ``regime``.
    used : Out(2)
        The regime the tick's turn reward is scored in: ``latched`` while an episode runs (with
        regime_from_start), else ``regime_now``.
    """

    def __init__(self, *, fixed: FixedParams):
        self._fixed = fx = check_fixed(fixed)
        d_bits = bits_for(fx.d_max_mm)
        members = {"d_left": In(d_bits), "d_front": In(d_bits), "d_right": In(d_bits),
                   "follow": In(1), "regime": Out(2), "regime_now": Out(2), "used": Out(2)}
        if fx.regime_from_layer1:
            members["l1"] = In(data.ArrayLayout(NID, N_L1_CLUSTERS))
        if fx.regime_from_start:
            members.update(ran=In(1), latched=In(2))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        fx = self._fixed
        d_front = self.d_front
        d_side = Mux(self.follow, self.d_right, self.d_left)
        d_min = Signal.like(d_front, name="turn_distance")
        m.d.comb += d_min.eq(Mux(d_front < d_side, d_front, d_side))
        m.d.comb += self.regime.eq(Mux(d_min < fx.turn_near_mm, 0,
                                       Mux(d_min > fx.turn_far_mm, 2, 1)))
        if fx.regime_from_layer1:
            # front near (D) or follow side near -> 0, side far -> 2, side at the target -> 1,
            # no follow-side neuron active -> the distances' regime
            now = Signal(2, name="turn_regime_layer1")
            m.d.comb += self.regime_now.eq(now)
            l1 = [self.l1[i] for i in range(N_L1_CLUSTERS)]
            l1_side = Mux(self.follow, l1[1 + 1], l1[1 + 0])
            near = Mux(self.follow, T.SIDE_NEURONS[1][0], T.SIDE_NEURONS[0][0])
            far = Mux(self.follow, T.SIDE_NEURONS[1][2], T.SIDE_NEURONS[0][2])
            with m.If(l1[0] == T.FRONT_NEURONS[0]):
                m.d.comb += now.eq(0)
            with m.Elif(l1_side < 0):
                m.d.comb += now.eq(self.regime)
            with m.Elif(l1_side == near):
                m.d.comb += now.eq(0)
            with m.Elif(l1_side == far):
                m.d.comb += now.eq(2)
            with m.Else():
                m.d.comb += now.eq(1)
        else:
            m.d.comb += self.regime_now.eq(self.regime)
        if fx.regime_from_start:
            used = Signal(2, name="turn_regime_used")
            m.d.comb += [used.eq(Mux(self.ran, self.latched, self.regime_now)),
                         self.used.eq(used)]
        else:
            m.d.comb += self.used.eq(self.regime_now)
        return m
