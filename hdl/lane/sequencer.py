"""The tick's sequence of passes (`hdl.schedule`): the INIT sweep after reset, then per tick
request

    IDLE     frame latched (distances clamped to d_max_mm), live counts latched
    L5       ceil(3 n_l5 / P) groups (`hdl.lane.l5_pass.L5Pass`)
    NEURON   ceil(n_neurons / P) groups (`hdl.lane.neuron_pass.NeuronPass`)
    TERMINAL ceil(n_terminals / P) groups (`hdl.lane.terminal_pass.TerminalPass`)
    CTRL0-6  the control steps, one a cycle, started after the last neuron write-back, in
             parallel with the terminal pass
    TAIL     until both have finished: ``done`` strobes

and the tick counter (``clock``, counted in CTRL6)."""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams

from .. import schedule
from ..consts import bits_for, check_fixed
from .common import M_BITS, N_MOVES, N_SLOTS, SONAR_BITS

__all__ = ["Sequencer", "group_shape", "base_shape"]


def group_shape(lanes: int):
    """The shape of a group number at P = lanes (the longest pass's groups)."""
    P = lanes
    return range(max(-(-T.N_TERMINALS // P), -(-N_SLOTS // P), -(-N_MOVES * T.N_L4 // P)) + 1)


def base_shape(lanes: int):
    """The shape of the layer-5 pass's connection slot (item g P = 3 base + move)."""
    return range(T.N_L4 + lanes)


class Sequencer(wiring.Component):
    """Which pass issues which group in which cycle.

    Parameters
    ----------
    fixed : FixedParams
        d_max_mm.
    lanes : int
        P.
    clock_bits : int
        The tick counter's width.

    Members
    -------
    tick, d_left, d_front, d_right, closest_sonar, follow, vetoed : In
        The controller's request and frame inputs.
    n_count, t_count, c_count : In
        The live neurons, terminals and layer-5 connections (`hdl.lane.growth.Growth`).
    busy, done, overrun : Out(1)
        The controller's outputs of the same names.
    idle, start : Out(1)
        Idle; a tick request accepted (idle & tick).
    init, init_addr : Out(1), Out(range(init_cycles + 1))
        The INIT sweep (`hdl.lane.memories.Memories`).
    frame_d_left, frame_d_front, frame_d_right, frame_sonar, frame_follow, frame_vetoed : Out
        The running tick's frame (distances clamped to d_max_mm).
    l5_issue, n_issue, t_issue : Out(1)
        The pass that issues a group this cycle.
    group, l5_base, l5_move : Out
        The group; in the layer-5 pass its first item's connection slot and movement.
    pass_neurons, pass_terminals, pass_connections : Out
        The live counts at the start of the tick.
    ctrl : Out(CONTROL_CYCLES)
        The one-hot control step.
    clock : Out(clock_bits)
        Ticks run (wraps).
    """

    def __init__(self, *, fixed: FixedParams, lanes: int, clock_bits: int):
        self._fixed = fx = check_fixed(fixed)
        self._lanes = P = lanes
        d_bits = bits_for(fx.d_max_mm)
        self.group_shape = group_shape(P)
        self.base_shape = base_shape(P)
        n_range, t_range, c_range = (range(T.N_NEURONS + 1), range(T.N_TERMINALS + 1),
                                     range(T.N_L4 + 1))
        super().__init__({
            "tick": In(1), "d_left": In(d_bits), "d_front": In(d_bits), "d_right": In(d_bits),
            "closest_sonar": In(SONAR_BITS), "follow": In(1), "vetoed": In(1),
            "n_count": In(range(N_SLOTS + 1)), "t_count": In(t_range), "c_count": In(c_range),
            "busy": Out(1), "done": Out(1), "overrun": Out(1), "idle": Out(1), "start": Out(1),
            "init": Out(1), "init_addr": Out(range(schedule.init_cycles(P) + 1)),
            "frame_d_left": Out(d_bits), "frame_d_front": Out(d_bits),
            "frame_d_right": Out(d_bits), "frame_sonar": Out(SONAR_BITS), "frame_follow": Out(1),
            "frame_vetoed": Out(1), "l5_issue": Out(1), "n_issue": Out(1), "t_issue": Out(1),
            "group": Out(self.group_shape), "l5_base": Out(self.base_shape),
            "l5_move": Out(M_BITS), "pass_neurons": Out(n_range),
            "pass_terminals": Out(t_range), "pass_connections": Out(c_range),
            "ctrl": Out(schedule.CONTROL_CYCLES), "clock": Out(clock_bits)})

    def elaborate(self, platform):
        m = Module()
        fx, P = self._fixed, self._lanes
        lg = P.bit_length() - 1
        init_addr, grp = self.init_addr, self.group
        last_grp = Signal.like(grp, name="last_group")
        n_tot, t_tot, c_tot = self.pass_neurons, self.pass_terminals, self.pass_connections
        l5_base, l5_mv = self.l5_base, self.l5_move
        idle, ctrl = self.idle, self.ctrl
        n_count, t_count, c_count = self.n_count, self.t_count, self.c_count
        ctl_sr = Signal(schedule.CONTROL_START + schedule.CONTROL_CYCLES - 1, name="ctl_sr")
        m.d.comb += ctrl.eq(ctl_sr[schedule.CONTROL_START - 1:])
        t_sr = Signal(schedule.TERMINAL_DRAIN, name="t_sr")
        ctl_fin = Signal(name="ctl_finished")
        t_fin = Signal(name="t_finished")
        m.d.sync += [ctl_sr.eq(ctl_sr << 1), t_sr.eq(t_sr << 1)]
        m.d.comb += self.start.eq(idle & self.tick)

        def groups(items):
            return (items + (P - 1)) >> lg

        m.d.comb += self.busy.eq(~idle)
        m.d.sync += self.done.eq(0)
        with m.If(self.tick & ~idle):
            m.d.sync += self.overrun.eq(1)

        with m.FSM(init="INIT"):
            with m.State("INIT"):
                m.d.comb += self.init.eq(1)
                m.d.sync += init_addr.eq(init_addr + 1)
                with m.If(init_addr == schedule.init_cycles(P) - 1):
                    m.next = "IDLE"
            with m.State("IDLE"):
                m.d.comb += idle.eq(1)
                with m.If(self.tick):
                    for reg, port in ((self.frame_d_left, self.d_left),
                                      (self.frame_d_front, self.d_front),
                                      (self.frame_d_right, self.d_right)):
                        m.d.sync += reg.eq(Mux(port > fx.d_max_mm, fx.d_max_mm, port))
                    m.d.sync += [self.frame_sonar.eq(self.closest_sonar),
                                 self.frame_follow.eq(self.follow),
                                 self.frame_vetoed.eq(self.vetoed),
                                 l5_base.eq(0), l5_mv.eq(0), grp.eq(0), n_tot.eq(n_count),
                                 t_tot.eq(t_count), c_tot.eq(c_count),
                                 ctl_fin.eq(0), t_fin.eq(0)]
                    with m.If(c_count != 0):
                        m.d.sync += last_grp.eq(groups(c_count * N_MOVES) - 1)
                        m.next = "L5"
                    with m.Else():
                        m.d.sync += last_grp.eq(groups(n_count) - 1)
                        m.next = "NEURON"
            with m.State("L5"):
                m.d.comb += self.l5_issue.eq(1)
                m.d.sync += grp.eq(grp + 1)
                with m.Switch(l5_mv):
                    for mv in range(N_MOVES):
                        with m.Case(mv):
                            m.d.sync += [l5_base.eq(l5_base + (mv + P) // N_MOVES),
                                         l5_mv.eq((mv + P) % N_MOVES)]
                with m.If(grp == last_grp):
                    m.d.sync += [grp.eq(0), last_grp.eq(groups(n_tot) - 1)]
                    m.next = "NEURON"
            with m.State("NEURON"):
                m.d.comb += self.n_issue.eq(1)
                m.d.sync += grp.eq(grp + 1)
                with m.If(grp == last_grp):
                    m.d.sync += [grp.eq(0), last_grp.eq(groups(t_tot) - 1), ctl_sr[0].eq(1)]
                    m.next = "TERMINAL"
            with m.State("TERMINAL"):
                m.d.comb += self.t_issue.eq(1)
                m.d.sync += grp.eq(grp + 1)
                with m.If(grp == last_grp):
                    m.d.sync += t_sr[0].eq(1)
                    m.next = "TAIL"
            with m.State("TAIL"):
                fin_c = ctl_fin | ctrl[-1]
                fin_t = t_fin | t_sr[-1]
                m.d.sync += [ctl_fin.eq(fin_c), t_fin.eq(fin_t)]
                with m.If(fin_c & fin_t):
                    m.d.sync += self.done.eq(1)
                    m.next = "IDLE"
        # (the control steps may also end while the terminal pass is still issuing)
        with m.If(ctrl[-1]):
            m.d.sync += ctl_fin.eq(1)
        with m.If(ctrl[6]):
            m.d.sync += self.clock.eq(self.clock + 1)
        return m
