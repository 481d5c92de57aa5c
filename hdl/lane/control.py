"""The wiring of the control steps (`Controller`'s and the control steps' testbench's): the turn
regime, the rewards, growth, the TD arithmetic, the episode and the motor latch, connected to
each other and to the tick's frame, active neurons, spikes and control step."""

from __future__ import annotations

from amaranth.hdl import Module
from amaranth.lib.wiring import connect

from model import topology as T
from model.fixed import FixedParams

from .common import N_MOVES

__all__ = ["wire_control_steps"]


def wire_control_steps(m: Module, fx: FixedParams, *, regime, reward, growth, td, episode, motor,
                       frame, sonar, follow, vetoed, active, spk, spk_out, ctrl,
                       start) -> None:
    """Connect the control steps' blocks (`hdl.lane.regime.TurnRegime`, `hdl.lane.reward.Reward`,
    `hdl.lane.growth.Growth`, `hdl.lane.td.TD`, `hdl.lane.episode.Episode`,
    `hdl.lane.motor.Motor`) in ``m``: ``frame`` the tick's (d_left, d_front, d_right), ``sonar``,
    ``follow`` and ``vetoed`` its other fields, ``active``
    the active neurons of CTRL0 on, ``spk`` and ``spk_out`` the raw and gated spikes, ``ctrl``
    the one-hot control step, ``start`` the tick request. Their memory requests and the
    motor's command are the caller's to connect."""
    d_left, d_front, d_right = frame
    m.d.comb += [regime.d_left.eq(d_left), regime.d_front.eq(d_front),
                 regime.d_right.eq(d_right), regime.follow.eq(follow)]
    if fx.regime_from_layer1:
        m.d.comb += [regime.l1[i].eq(active[c]) for i, c in enumerate(T.L1_CLUSTERS)]
    if fx.regime_from_start:
        m.d.comb += [regime.ran.eq(episode.ran), regime.latched.eq(episode.hold_regime)]
    m.d.comb += [reward.d_front.eq(d_front), reward.sonar.eq(sonar), reward.follow.eq(follow),
                 reward.regime.eq(regime.used)]
    if fx.turn_from_start:
        m.d.comb += [reward.ran.eq(episode.ran), reward.start_value.eq(episode.hold_value)]
    m.d.comb += [growth.ctrl.eq(ctrl), growth.active.eq(active), growth.spk_out.eq(spk_out)]
    m.d.comb += [td.ctrl.eq(ctrl), td.j.eq(episode.ep_j), td.m.eq(episode.ep_m),
                 td.l.eq(episode.ep_connection_slot), td.t.eq(episode.t),
                 td.forward.eq(reward.forward), td.turn.eq(reward.turn),
                 td.turn_start.eq(reward.turn_start), td.commit.eq(episode.commit),
                 td.start.eq(episode.start & episode.first_start),
                 td.start_j.eq(episode.start_j), td.start_m.eq(episode.start_m)]
    m.d.comb += [episode.ctrl.eq(ctrl), episode.start_tick.eq(start), episode.active.eq(active),
                 episode.spk.eq(spk), episode.l5_conn.eq(growth.l5_conn),
                 episode.regime_now.eq(regime.regime_now), episode.ase_new.eq(td.ase_new),
                 episode.vetoed.eq(vetoed)]
    m.d.comb += [episode.ase[k].eq(td.ase[k]) for k in range(N_MOVES)]
    for side in range(2):
        connect(m, growth.connect[side], episode.connect[side])
    if fx.forward_stop_mm:
        m.d.comb += episode.d_front.eq(d_front)
    if fx.relearn_ticks:
        m.d.comb += [episode.follow.eq(follow), episode.regime.eq(regime.regime)]
    if fx.turn_from_start:
        m.d.comb += episode.value.eq(reward.value)
    m.d.comb += [motor.stop.eq(episode.stop), motor.start.eq(episode.start),
                 motor.start_m.eq(episode.start_m), motor.step.eq(ctrl[6]),
                 motor.fired.eq(spk[T.L5_BASE:T.L5_BASE + N_MOVES]),
                 motor.ep_run.eq(episode.ep_run), motor.ep_m.eq(episode.ep_m)]
