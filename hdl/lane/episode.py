"""The learning protocol's bookkeeping, `model.blocks.learning.step` but its TD arithmetic
(`hdl.lane.td.TD`): the episode state S.ep, epoch[j, m], cut[j, m], complete[j], and the
variants' state H (`model.controller.new_hold`), over the control steps:

    CTRL0  the epoch's operands: t = epoch[j, m] + 1, the tick in the epoch, whether layer 1 (or
           the layer-4 winner, C.winner_interrupt) changed, whether the epoch ends (C.forward_stop:
           a learning forward at the stop distance ends it; a vetoed tick ends it unscored); H:
           the winners and how long they have held (`_track_winners`), relearning
           (C.relearn_ticks: the completed follow-side winner's complete bit, epoch and cut rows
           cleared; its ASE items in CTRL1-3)
    CTRL4  the epoch committed: epoch[j, m] = t, and at the movement's end the cut rules
           (`golden.td.forward_cut`, `golden.td.turn_cut`) and complete[j]; an interrupted
           episode stops, else the next epoch starts. A stopped forward is cut. A vetoed
           movement: epoch[j, m] = epochs, no TD write, the cut rules on the ASE as they are,
           then cut[j, m]
    CTRL5  no episode running: a layer-4 winner that fires, is connected to layer 5 and is not
           complete (and has held C.start_hold_ticks) starts the first movement of its order whose
           epochs are not done
    CTRL6  connect_layer5's new connections (`hdl.lane.growth.Growth`): their epoch and cut rows
           cleared
"""

from __future__ import annotations

from amaranth.hdl import Array, Cat, Const, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.blocks import learning as LP
from model.blocks.selforg import PERMUTATIONS
from model.fixed import ASE_BITS, FixedParams

from ..consts import bits_for, check_fixed, rom
from ..schedule import CONTROL_CYCLES
from .common import J_BITS, M_BITS, N_L1_CLUSTERS, N_MOVES, NID, fires, layer4_offset, mul_const
from .memories import Geometry
from .reward import VALUE_BITS

__all__ = ["Connection", "Episode"]


class Connection(wiring.Signature):
    """A layer-4 neuron j connected to layer 5 in CTRL6 (``ok``)."""

    def __init__(self):
        super().__init__({"ok": Out(1), "j": Out(J_BITS)})


class Episode(wiring.Component):
    """The learning movement and its epochs.

    Parameters
    ----------
    fixed : FixedParams
        epoch_ticks, epochs, ase_init, turn_small_difference, forward_stop_mm, winner_interrupt,
        start_hold_ticks, relearn_ticks, regime_from_start, turn_from_start, ...
    orders : sequence of int
        Each layer-4 neuron's movement order (`model.blocks.selforg.movement_orders`; an index
        of `model.blocks.selforg.PERMUTATIONS`): a ROM.
    hold : bool
        Whether the variants' state H is held (`hdl.controller.has_hold`).
    geometry : Geometry
        The memories: the client ``episode`` (connection_slot_of, relearning's ASE writes).

    Members
    -------
    ctrl : In(CONTROL_CYCLES)
    start_tick : In(1)
        The tick request (``ran`` latches ep_run).
    active : In(ArrayLayout(NID, N_CLUSTERS))
        The tick's active neurons (`hdl.lane.activity.Activity.active_now`).
    spk, l5_conn : In(N_NEURONS), In(N_L4)
        The tick's raw spikes; the layer-4 neurons connected to layer 5.
    d_front : In(bits_for(d_max_mm))
        The frame's front distance (only with forward_stop_mm).
    vetoed : In(1)
        The frame's: the last command was not driven (`model.blocks.learning`).
    follow, regime : In(1), In(2)
        The follow side and the distances' turn regime + 1 (only with relearn_ticks).
    regime_now, value : In(2), In(VALUE_BITS)
        What a starting episode latches: the regime (with H) and (13)'s value (turn_from_start).
    ase_new, ase : In(ASE_BITS), In(ASE_BITS).array(3)
        The TD results (`hdl.lane.td.TD`), for the cut rules.
    connect : In(Connection()).array(2)
        connect_layer5's connections of the tick, per side.
    mem : Out(geometry.client("episode"))
    ep_run, ep_j, ep_m, ep_t, ep_chg, ep_l1 : Out
        S.ep: running, l4 index, movement, tick in epoch, changed, the active layer-1 neurons at
        the epoch's start.
    ep_connection_slot : Out(J_BITS)
        The connection slot of ep_j.
    complete, epoch, cut : Out
        complete[j], epoch[j, m], cut[j, m].
    hold_winner, hold_regime, hold_ticks, hold_out, hold_value : Out
        H (each only when its variant is on; hold_regime is turn_regime + 1).
    ran : Out(1)
        An episode ran at the start of the tick (with regime_from_start or turn_from_start).
    t : Out(bits_for(epochs) + 1)
        The epoch that ends, for the TD arithmetic (from CTRL1).
    commit, stop : Out(1)
        CTRL4: the epoch ends scored (the TD results are written); a forward stop or a veto
        ended it (the latched movement is cleared).
    start, start_j, start_m, first_start : Out(1), Out(J_BITS), Out(M_BITS), Out(1)
        CTRL5: (start_j, start_m) starts; for the first time (td.start).
    """

    def __init__(self, *, fixed: FixedParams, orders, hold: bool, geometry: Geometry):
        self._fixed = fx = check_fixed(fixed)
        self._orders = tuple(int(o) for o in orders)
        self._hold = bool(hold)
        self._geo = geometry
        epoch_bits = bits_for(fx.epochs)
        members = {
            "ctrl": In(CONTROL_CYCLES), "start_tick": In(1),
            "active": In(data.ArrayLayout(NID, T.N_CLUSTERS)), "spk": In(T.N_NEURONS),
            "l5_conn": In(T.N_L4), "regime_now": In(2), "ase_new": In(ASE_BITS),
            "ase": In(ASE_BITS).array(N_MOVES), "connect": In(Connection()).array(2),
            "mem": Out(geometry.client("episode")),
            "ep_run": Out(1), "ep_j": Out(J_BITS), "ep_m": Out(M_BITS),
            "ep_t": Out(bits_for(fx.epoch_ticks)), "ep_chg": Out(1),
            "ep_l1": Out(data.ArrayLayout(NID, N_L1_CLUSTERS)), "ep_connection_slot": Out(J_BITS),
            "vetoed": In(1),
            "complete": Out(T.N_L4),
            "epoch": Out(data.ArrayLayout(data.ArrayLayout(epoch_bits, N_MOVES), T.N_L4)),
            "cut": Out(data.ArrayLayout(data.ArrayLayout(1, N_MOVES), T.N_L4)),
            "t": Out(epoch_bits + 1), "commit": Out(1), "stop": Out(1), "start": Out(1),
            "start_j": Out(J_BITS), "start_m": Out(M_BITS), "first_start": Out(1)}
        if fx.forward_stop_mm:
            members["d_front"] = In(bits_for(fx.d_max_mm))
        if fx.relearn_ticks:
            members.update(follow=In(1), regime=In(2))
        if fx.turn_from_start:
            members["value"] = In(VALUE_BITS)
        if fx.regime_from_start or fx.turn_from_start:
            members["ran"] = Out(1)
        if self._hold:
            members["hold_winner"] = Out(data.ArrayLayout(NID, 2), init=[-1, -1])
            members["hold_regime"] = Out(2, init=1)      # turn_regime + 1
            if fx.start_hold_ticks:
                members["hold_ticks"] = Out(data.ArrayLayout(bits_for(fx.start_hold_ticks), 2))
            if fx.relearn_ticks:
                members["hold_out"] = Out(range(fx.relearn_ticks + 1))
            if fx.turn_from_start:
                members["hold_value"] = Out(VALUE_BITS)      # (13)'s value at the start
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        fx, mem = self._fixed, self.mem
        P, lg = self._geo.lanes, self._geo.lane_bits
        ctrl = self.ctrl
        ep_run, ep_j, ep_m, ep_t, ep_chg, ep_l1 = (self.ep_run, self.ep_j, self.ep_m, self.ep_t,
                                                    self.ep_chg, self.ep_l1)
        ep_l = self.ep_connection_slot
        complete, epoch, cut = self.complete, self.epoch, self.cut
        # (j, m) access by Value indices: multiplexers / decoders
        epoch_bits = bits_for(fx.epochs)
        epoch_at = Array(Array(epoch[j][k] for k in range(N_MOVES)) for j in range(T.N_L4))
        cut_at = Array(Array(cut[j][k] for k in range(N_MOVES)) for j in range(T.N_L4))
        epoch_row = Array(epoch.as_value().word_select(j, epoch_bits * N_MOVES)
                          for j in range(T.N_L4))
        cut_row = Array(cut.as_value().word_select(j, N_MOVES) for j in range(T.N_L4))
        active = self.active
        l1_now = [active[c] for c in T.L1_CLUSTERS]
        winner = [active[T.C_L4[side]] for side in range(2)]
        if fx.regime_from_start or fx.turn_from_start:
            # whether an episode runs at the start of the tick (ep_run does not change before
            # CTRL4)
            with m.If(self.start_tick):
                m.d.sync += self.ran.eq(ep_run)

        # -- CTRL0: the epoch's operands (learning.step, first half) ------------------------------
        q_t = self.t                                          # epoch[j, m] + 1
        q_tick = Signal.like(ep_t, name="td_tick")
        q_chg = Signal(name="td_changed")
        q_end = Signal(name="td_epoch_end")
        end = ep_t + 1 == fx.epoch_ticks
        if fx.forward_stop_mm:
            # C.forward_stop: a learning forward whose dfront falls to the stop ends this tick
            q_stop = Signal(name="td_forward_stop")
            stop = ep_run & (ep_m == LP.FORWARD) & (self.d_front <= fx.forward_stop_mm)
            end = end | stop
            with m.If(ctrl[0]):
                m.d.sync += q_stop.eq(stop)
        # a vetoed learning movement is not scored: its epoch ends now, unscored
        q_veto = Signal(name="td_vetoed")
        end = end | self.vetoed
        with m.If(ctrl[0]):
            m.d.sync += q_veto.eq(self.vetoed)
        changed = Cat(*[l1_now[i] != ep_l1[i] for i in range(N_L1_CLUSTERS)]).any()
        chg = ep_chg | changed
        if fx.winner_interrupt:          # the layer-4 winner of the episode's cluster changed
            chg = chg | (Mux(ep_j >= T.N_L3, winner[1], winner[0]) != T.L4_BASE[0] + ep_j)
        with m.If(ctrl[0]):
            m.d.sync += [q_t.eq(epoch_at[ep_j][ep_m] + 1), q_tick.eq(ep_t + 1),
                         q_chg.eq(chg), q_end.eq(ep_run & end)]

        # -- CTRL4: commit the epoch (learning.step, _finish) ---------------------------------
        m.d.comb += self.commit.eq(ctrl[4] & ep_run & q_end & ~q_veto)
        with m.If(ctrl[4] & ep_run):
            m.d.sync += [ep_t.eq(q_tick), ep_chg.eq(q_chg)]
            with m.If(q_end):
                # epoch[j, m] = t (epochs at a forward stop or a veto) and the finish of a
                # movement
                q_fin = q_veto
                if fx.forward_stop_mm:
                    q_fin = q_fin | q_stop
                q_e = Mux(q_fin, fx.epochs, q_t)
                m.d.comb += self.stop.eq(q_fin)
                e_new = [Mux(ep_m == k, q_e, epoch_at[ep_j][k]) for k in range(N_MOVES)]
                a_new = [Mux((ep_m == k) & ~q_veto, self.ase_new, self.ase[k])
                         for k in range(N_MOVES)]
                m.d.sync += epoch_at[ep_j][ep_m].eq(q_e)
                with m.If(q_e == fx.epochs):
                    m.d.sync += ep_run.eq(0)
                    done_all = Cat(*[e >= fx.epochs for e in e_new]).all()
                    a_l, a_r = a_new[LP.LEFT], a_new[LP.RIGHT]
                    diff = Signal(ASE_BITS, name="turn_cut_difference")
                    m.d.comb += diff.eq(Mux(a_l > a_r, a_l - a_r, a_r - a_l))
                    which = Signal(2, name="turn_cut_which")         # bit 0 left, bit 1 right
                    m.d.comb += which.eq(Mux(diff < fx.turn_small_difference, 3,
                                             Mux(a_l < a_r, 1, 2)))
                    m.d.sync += complete.bit_select(ep_j, 1).eq(done_all)
                    with m.If(ep_m == LP.FORWARD):
                        f_cut = a_new[LP.FORWARD] < fx.ase_init                # forward_cut
                        if fx.forward_stop_mm:
                            f_cut = f_cut | q_stop          # a stopped forward is cut
                        with m.If(f_cut):
                            m.d.sync += cut_at[ep_j][LP.FORWARD].eq(1)
                    with m.Elif((e_new[LP.LEFT] == fx.epochs) & (e_new[LP.RIGHT] == fx.epochs)):
                        m.d.sync += [cut_at[ep_j][LP.LEFT].eq(which[0]),
                                     cut_at[ep_j][LP.RIGHT].eq(which[1])]
                    with m.If(q_veto):
                        m.d.sync += cut_at[ep_j][ep_m].eq(1)      # the vetoed movement
                with m.Elif(q_chg):
                    m.d.sync += ep_run.eq(0)            # interrupted
                with m.Else():
                    m.d.sync += [ep_t.eq(0), ep_chg.eq(0)] + [
                        ep_l1[i].eq(l1_now[i]) for i in range(N_L1_CLUSTERS)]

        # -- CTRL0-3: the variants' state H (learning._track_winners, at the start of step) ----
        if self._hold:
            with m.If(ctrl[0]):
                for side in range(2):
                    m.d.sync += self.hold_winner[side].eq(winner[side])
                    if fx.start_hold_ticks:         # how long the winner has held, saturating
                        h_t = self.hold_ticks[side]
                        with m.If(winner[side] != self.hold_winner[side]):
                            m.d.sync += h_t.eq(0)
                        with m.Elif(h_t < fx.start_hold_ticks):
                            m.d.sync += h_t.eq(h_t + 1)
        if fx.relearn_ticks:
            # relearning: relearn_ticks out of the target distance (regime not 0) with no episode
            # running; the completed follow-side winner j is then learned again: in CTRL0 its
            # complete bit, epoch and cut rows, in CTRL1-3 one of its ASE items each (3 l + m,
            # connection slot l; at P < 3 two may share a bank) back to ase_init
            h_out = self.hold_out
            regime = self.regime
            w = Mux(self.follow, winner[1], winner[0])
            r_j = Signal(J_BITS, name="relearn_j")
            m.d.comb += r_j.eq(w - T.L4_BASE[0])
            fire = Signal(name="relearn")
            m.d.comb += fire.eq((regime != 1) & ~ep_run & (h_out >= fx.relearn_ticks - 1)
                                & (w >= 0) & complete.bit_select(r_j, 1))
            r_q = Signal(name="relearn_q")
            r_item = Signal(range(N_MOVES * T.N_L4), name="relearn_item")
            r_l = mem.connection_slot_of_rd[0]
            m.d.comb += r_l.addr.eq(r_j)
            with m.If(ctrl[0]):
                m.d.sync += r_q.eq(fire)
                with m.If((regime == 1) | ep_run | fire):
                    m.d.sync += h_out.eq(0)
                with m.Elif(h_out < fx.relearn_ticks):
                    m.d.sync += h_out.eq(h_out + 1)
                with m.If(fire):
                    m.d.sync += [complete.bit_select(r_j, 1).eq(0), epoch_row[r_j].eq(0),
                                 cut_row[r_j].eq(0),
                                 r_item.eq(mul_const(r_l.data, N_MOVES))]
            for k in range(N_MOVES):
                item = r_item + k
                with m.If(ctrl[1 + k] & r_q):
                    for b in range(P):
                        with m.If((item[:lg] == b) if lg else Const(1)):
                            m.d.comb += [mem.ase_wr[b].addr.eq(item >> lg),
                                         mem.ase_wr[b].data.eq(fx.ase_init),
                                         mem.ase_wr[b].en.eq(1)]

        # -- CTRL5: start (or resume) a learning movement -------------------------------------
        perms = [PERMUTATIONS[o] for o in self._orders]
        cand = []
        for side in range(2):
            n = winner[side]
            j = layer4_offset(m, n, f"start_j_{side}")
            ok = Signal(name=f"start_ok_{side}")
            start = (fires(n, self.spk) & self.l5_conn.bit_select(j, 1)
                     & ~complete.bit_select(j, 1))
            if fx.start_hold_ticks:       # the winner has held start_hold_ticks
                start = start & (self.hold_ticks[side] >= fx.start_hold_ticks)
            m.d.comb += ok.eq(start)
            cand.append((ok, j))
        s_ok = Signal(name="start_ok")
        s_j, s_m = self.start_j, self.start_m
        m.d.comb += [s_ok.eq(cand[0][0] | cand[1][0]),
                     s_j.eq(Mux(cand[0][0], cand[0][1], cand[1][1]))]
        perm_rom = [rom(m, s_j, [p[k] for p in perms], name=f"start_perm{k}", width=M_BITS)
                    for k in range(N_MOVES)]
        # the first movement of the neuron's order whose epochs are not done
        pending = [Signal(name=f"start_open{k}") for k in range(N_MOVES)]
        for k in range(N_MOVES):
            m.d.comb += pending[k].eq(epoch_at[s_j][perm_rom[k]] < fx.epochs)
        with m.If(pending[0]):
            m.d.comb += s_m.eq(perm_rom[0])
        for k in range(1, N_MOVES):
            with m.Elif(pending[k]):
                m.d.comb += s_m.eq(perm_rom[k])
        l_port = mem.connection_slot_of_rd[1 if fx.relearn_ticks else 0]
        m.d.comb += l_port.addr.eq(s_j)
        m.d.comb += self.start.eq(ctrl[5] & ~ep_run & s_ok)
        with m.If(self.start):
            m.d.comb += self.first_start.eq(epoch_at[s_j][s_m] == 0)
            m.d.sync += [ep_run.eq(1), ep_j.eq(s_j), ep_m.eq(s_m), ep_t.eq(0), ep_chg.eq(0),
                         ep_l.eq(l_port.data)]
            m.d.sync += [ep_l1[i].eq(l1_now[i]) for i in range(N_L1_CLUSTERS)]
            if self._hold:
                m.d.sync += self.hold_regime.eq(self.regime_now)
            if fx.turn_from_start:
                m.d.sync += self.hold_value.eq(self.value)

        # -- CTRL6: connect_layer5's new connections start with no epoch and no cut -----------
        with m.If(ctrl[6]):
            for c in self.connect:
                with m.If(c.ok):
                    m.d.sync += [epoch_row[c.j].eq(0), cut_row[c.j].eq(0)]
        return m
