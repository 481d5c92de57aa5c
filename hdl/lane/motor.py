"""The motor latch, `model.blocks.motor.step` (C.persist_l1 and C.stop_l1 off): the first
layer-5 spike opens a window of motor_window ticks, the neurons that spike in it are latched when
it closes; a learning movement's start latches its movement (`model.blocks.learning.step`), a
forward stop (C.forward_stop) or a veto clears it; while a learning movement runs it is the
command."""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model.fixed import FixedParams

from ..consts import bits_for, check_fixed
from .common import M_BITS, N_MOVES

__all__ = ["Motor"]


class Motor(wiring.Component):
    """S.motor = [latch, window, fired] and the command.

    Parameters
    ----------
    fixed : FixedParams
        motor_window.

    Members
    -------
    stop : In(1)
        CTRL4: a forward stop or a veto ends the learning movement; the latch is cleared.
    start, start_m : In(1), In(M_BITS)
        CTRL5: a learning movement starts: the latch takes it, the window closes.
    step : In(1)
        CTRL6: `motor.step` with this tick's layer-5 spikes, the command latched.
    fired : In(3)
        The layer-5 spikes of the tick (bit 0 forward, 1 left, 2 right).
    ep_run, ep_m : In(1), In(M_BITS)
        The learning movement, if one runs (after CTRL4-5).
    motor_latch, motor_win, motor_fired : Out(3), Out(bits_for(motor_window)), Out(3)
        S.motor[0], S.motor[1], S.motor[2].
    motor : Out(3)
        The command of the last tick: 1 << ep_m while a learning movement runs, else the latch.
    """

    def __init__(self, *, fixed: FixedParams):
        self._fixed = fx = check_fixed(fixed)
        super().__init__({
            "stop": In(1), "start": In(1), "start_m": In(M_BITS), "step": In(1),
            "fired": In(N_MOVES), "ep_run": In(1), "ep_m": In(M_BITS),
            "motor_latch": Out(N_MOVES), "motor_win": Out(bits_for(fx.motor_window)),
            "motor_fired": Out(N_MOVES), "motor": Out(N_MOVES)})

    def elaborate(self, platform):
        m = Module()
        fx = self._fixed
        latch, win, fired_w = self.motor_latch, self.motor_win, self.motor_fired
        with m.If(self.stop):
            m.d.sync += latch.eq(0)        # the latched forward does not go on
        with m.If(self.start):
            m.d.sync += [latch.eq(1 << self.start_m), win.eq(0)]
        fired = self.fired
        w1 = Signal.like(win, name="motor_win_1")
        f1 = Signal.like(fired_w, name="motor_fired_1")
        m.d.comb += [w1.eq(win), f1.eq(fired_w)]
        with m.If(win == 0):
            with m.If(fired != 0):
                m.d.comb += [w1.eq(fx.motor_window), f1.eq(fired)]
        with m.Else():
            m.d.comb += f1.eq(fired_w | fired)
        w2 = Signal.like(win, name="motor_win_2")
        l2 = Signal.like(latch, name="motor_latch_2")
        m.d.comb += [w2.eq(w1), l2.eq(latch)]
        with m.If(w1 > 0):
            m.d.comb += w2.eq(w1 - 1)
            with m.If(w1 == 1):
                m.d.comb += l2.eq(f1)
        with m.If(self.step):
            m.d.sync += [win.eq(w2), fired_w.eq(f1), latch.eq(l2),
                         self.motor.eq(Mux(self.ep_run, 1 << self.ep_m, l2))]
        return m
