"""The rewards (12), (13) of one tick's frame for both kinds of movement, `model.golden.td.reward`
with (13)'s value `model.blocks.receptors.turn_value` (C.turn_from_start: scored on its change
since the movement started, `model.blocks.learning.value_from_start`). Combinational; the values
are ROMs filled by the golden functions (`hdl.controller.td_ranges`)."""

from __future__ import annotations

from amaranth.hdl import Cat, Const, Module, Mux, Signal, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model.blocks import learning as LP
from model.blocks.receptors import TURN_VALUE_MAX
from model.fixed import TD_ONE, FixedParams

from ..consts import bits_for, check_fixed, mulc_const, rom
from .common import SONAR_BITS

__all__ = ["Reward", "VALUE_BITS"]

VALUE_BITS = bits_for(TURN_VALUE_MAX)


class Reward(wiring.Component):
    """r(S) of the tick for a forward and for a turn.

    Parameters
    ----------
    fixed : FixedParams
        front_far_mm, forward_offset_mm, k_per_mm, s_per_mm, d_max_mm, turn_from_start.
    td : hdl.controller.TdRanges
        The golden rewards by Cat(sonar, follow, regime + 1) (``turn_reward``), (13)'s value by
        the same (``turn_value``), the reward of each value (``value_reward``), r_bits.

    Members
    -------
    d_front : In(bits_for(d_max_mm))
    sonar, follow : In(4), In(1)
    regime : In(2)
        The regime the turn is scored in, + 1 (`hdl.lane.regime.TurnRegime.used`).
    ran, start_value : In(1), In(VALUE_BITS)
        An episode runs at the start of the tick, and (13)'s value at its start (only with
        turn_from_start).
    forward, turn : Out(r_bits)
        reward(FORWARD) and reward(LEFT or RIGHT) of the tick (the turn's from its value's change
        while an episode runs, with turn_from_start).
    turn_start : Out(r_bits)
        The turn reward r(S0) a starting turn is given: ``turn``, or with turn_from_start the
        reward of TURN_KEPT.
    value : Out(VALUE_BITS)
        (13)'s value of the tick, which a starting episode latches (only with turn_from_start).
    """

    def __init__(self, *, fixed: FixedParams, td):
        self._fixed = fx = check_fixed(fixed)
        self._td = td
        r_bits = td.r_bits
        members = {"d_front": In(bits_for(fx.d_max_mm)), "sonar": In(SONAR_BITS),
                   "follow": In(1), "regime": In(2), "forward": Out(r_bits), "turn": Out(r_bits),
                   "turn_start": Out(r_bits)}
        if fx.turn_from_start:
            members.update(ran=In(1), start_value=In(VALUE_BITS), value=Out(VALUE_BITS))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        fx, td = self._fixed, self._td
        r_bits = td.r_bits
        situation = Cat(self.sonar, self.follow, self.regime)
        if fx.turn_from_start:
            # TURN_KEPT + (13)'s value - its value at the start, clamped to 0..TURN_VALUE_MAX,
            # while an episode runs; a starting one scores TURN_KEPT
            v_abs = rom(m, situation, td.turn_value, name="turn_value", width=VALUE_BITS)
            change = Signal(signed(VALUE_BITS + 2), name="turn_value_change")
            m.d.comb += change.eq(LP.TURN_KEPT + v_abs - self.start_value)
            v_used = Signal(VALUE_BITS, name="turn_value_used")
            m.d.comb += v_used.eq(Mux(~self.ran, v_abs, Mux(change < 0, 0, Mux(
                change > TURN_VALUE_MAX, TURN_VALUE_MAX, change))))
            m.d.comb += [self.turn.eq(rom(m, v_used, td.value_reward, name="reward_turn",
                                          width=r_bits)),
                         self.turn_start.eq(Const(td.value_reward[LP.TURN_KEPT], r_bits)),
                         self.value.eq(v_abs)]
        else:
            r_turn = rom(m, situation, td.turn_reward, name="reward_turn", width=r_bits)
            m.d.comb += [self.turn.eq(r_turn), self.turn_start.eq(r_turn)]
        d = self.d_front
        m.d.comb += self.forward.eq(Mux(d >= fx.front_far_mm, TD_ONE,
                                        mulc_const(fx.forward_offset_mm + d, fx.k_per_mm,
                                                   fx.s_per_mm)))
        return m
