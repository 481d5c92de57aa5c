"""The whole controller on P parallel lanes, bit-exact `model.kernel` tick by tick.

`Controller(fixed=, seed=, lanes=P)` holds every state variable of `model.controller.State`
(except the ASE log) and runs one kernel tick per ``tick`` request as a sequence of passes over
the live part of the network, each issuing one group of P items per cycle into the P lanes'
pipelined units (`hdl.schedule` gives the cycle count):

    IDLE     frame latched (distances clamped to d_max_mm), ReceptorBank advanced, live counts
             and last tick's gated spikes (``spk_prev``) latched
    L5       for each layer-5 connection (in connection-slot order) and each movement m: y of its
             layer-5 terminal x ASE (Layer5Input), summed into I_m if the connection transmits
             (the transmit mask from the episode state at the start of the tick)
    NEURON   for each live neuron (slot order, then the three layer-5 neurons): slot word (the
             two input terminals) -> two y reads -> input current (own class y << 4, GateInput,
             or I_m) -> MembraneUnit -> v, refractory, trace written back; the raw spike into
             ``spk``; a per-cluster argmax of the new traces -> ``active``
    TERMINAL for each live terminal: x, y, U and last tick's gated spike -> SynapseUnit -> back
    CTRL0-6  (started after the last neuron write-back, in parallel with the terminal pass)
             layer-4 winner-take-all (``spk_out``), growth of layers 2-4, the TD protocol
             (epoch count, interruption, V, delta, ASE, cut rules, movement start),
             connect_layer5, the motor latch; ``done`` strobes after both have finished

The protocol variants of `model.params` (docs/learning.md) are generated only when on, so the
netlist of `paper_protocol()` is the paper's protocol alone: activity hysteresis (the argmax
result corrected against last tick's active neuron, written back in CTRL0), winner-change
interruption, the start hold, the regime latched at the start, relearning (CTRL0, its ASE writes
in CTRL1-3), the turn scored on its change since the start (a value ROM, the start's value
latched with the regime, the reward of the clamped change), with their state H in registers and
the readback region ``hold`` (`has_hold`). Longer turn epochs are refused.

Live items sit in *slots* in growth order; slot s is address s // P of bank s % P, so every
group of P items is spread over the P banks and a pass over n items takes ceil(n / P) cycles.
All y reads of the L5 and NEURON passes happen before the TERMINAL pass writes y, and the
TERMINAL pass reads ``spk_prev``: the kernel's "state at the start of the tick" by construction.
After reset an INIT sweep rewrites every memory word with its initial value (``busy`` high).

Every width and constant comes from `model.fixed.FixedParams`, `model.topology` and the golden
functions themselves (the turn-reward ROM is filled by evaluating `model.golden.td.reward` with
`model.blocks.receptors.turn_value`); the movement orders are a ROM of
`model.blocks.selforg.movement_orders(seed, away_first=...)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from amaranth.hdl import (ClockDomain, ClockSignal, DomainRenamer, Module, ResetSignal, Signal,
                          signed)
from amaranth.lib import wiring
from amaranth.lib.wiring import connect

from model import golden
from model import topology as T
from model.blocks import learning as LP
from model.blocks.receptors import TURN_VALUE_MAX, turn_value
from model.blocks.selforg import movement_orders
from model.controller import golden_constants
from model.fixed import ASE_BITS, MEM_BITS, ONE, FixedParams, mulc
from model.frame import N_FRAME, N_SONARS
from model.state import EP_FIELDS, initial, readback_regions

from . import contract, schedule
from .consts import bits_for, check_fixed
from .lane.activity import Activity
from .lane.common import NEURON_BITS, NID, N_MOVES, N_SLOTS, SONAR_BITS, TID, signed_bits
from .lane.control import wire_control_steps
from .lane.episode import Episode
from .lane.growth import Growth
from .lane.l5_pass import L5Pass
from .lane.memories import Geometry, Memories, join
from .lane.motor import Motor
from .lane.neuron_pass import NeuronPass
from .lane.readback import Readback
from .lane.regime import TurnRegime
from .lane.reward import Reward
from .lane.sequencer import Sequencer
from .lane.td import TD
from .lane.terminal_pass import TerminalPass
from .receptors import ReceptorBank
from .synapse import X_BITS

__all__ = ["Controller", "Region", "REGIONS", "REGION", "RB_LATENCY", "td_ranges", "signed_bits",
           "has_hold"]

assert T.L5_BASE + N_MOVES == T.N_NEURONS



# the golden state after reset: its live items are the always-live ones (the first slots)
_INITIAL = initial(np.int64, ONE, 0, away_first=False)   # (its movement orders unused)
FIXED_TERMINALS = tuple(int(k) for k in np.flatnonzero(_INITIAL.t_live))
# the always-live neurons take the first neuron slots: the three layer-5 neurons (so that their
# input sums, complete after the L5 pass, reach them at a fixed position), then layer 1 and L, M
_LIVE0 = [int(n) for n in np.flatnonzero(_INITIAL.n_live)]
FIXED_NEURONS = tuple(n for n in _LIVE0 if n >= T.L5_BASE) + tuple(
    n for n in _LIVE0 if n < T.L5_BASE)
assert FIXED_NEURONS[:N_MOVES] == tuple(range(T.L5_BASE, T.N_NEURONS))
_TABLES = T.static_tables()


def term_info(k: int) -> int:
    """A terminal info word, Cat(from_receptor, source, cls): terminal k's spike source (a
    receptor, or a neuron's gated spike of last tick) and synapse class (`T.static_tables`)."""
    src, cls = int(_TABLES["t_src"][k]), int(_TABLES["t_cls"][k])
    return int(src < 0) | ((-1 - src if src < 0 else src) << 1) | (cls << (1 + NEURON_BITS))


def slot_word(in0: int, in1: int, neuron: int) -> int:
    """A neuron slot word, Cat(in0, in1, neuron): the two inputs as terminal slots, -1 none."""
    mask = (1 << TID.width) - 1
    return (in0 & mask) | ((in1 & mask) << TID.width) | (neuron << 2 * TID.width)


# the protocol variants of model.params (docs/learning.md) the RTL does not implement, and
# their "off" values (the others are generated only when on: `Controller`)
_VARIANTS_OFF = {"turn_epoch_ticks": lambda fx: fx.epoch_ticks, "persist_l1": lambda fx: 0,
                 "stop_l1": lambda fx: 0, "relearn_progress_mm": lambda fx: 0}


def has_hold(fixed: FixedParams) -> bool:
    """Whether the controller holds the variants' state H (`model.controller.new_hold`: the
    layer-4 winners, their hold counters, the latched turn regime, the time out of the target
    distance, the turn value at the movement's start) and its readback region ``hold``: when a
    variant that reads H is on."""
    return bool(fixed.start_hold_ticks or fixed.regime_from_start or fixed.relearn_ticks
                or fixed.turn_from_start)




@dataclass(frozen=True)
class TdRanges:
    """Value ranges of the TD datapath (`model.golden.td`), from the golden functions."""
    reward: tuple[int, int]
    v: tuple[int, int]
    v_prev: tuple[int, int]
    delta: tuple[int, int]
    ase_raw: tuple[int, int]
    # golden reward(0) for d_front = 0..d_max_mm; golden reward(1) by Cat(sonar, follow, regime+1)
    forward_reward: tuple[int, ...] = field(repr=False)
    turn_reward: tuple[int, ...] = field(repr=False)
    # (13)'s value by Cat(sonar, follow, regime+1), and golden reward(1) of each value
    turn_value: tuple[int, ...] = field(repr=False)
    value_reward: tuple[int, ...] = field(repr=False)

    @property
    def r_bits(self) -> int:
        return bits_for(self.reward[1])

    @property
    def v_bits(self) -> int:
        return signed_bits(*self.v_prev)


def td_ranges(fixed: FixedParams) -> TdRanges:
    """Evaluate the golden reward over every input and propagate intervals through (10), (11),
    (14): the widths of r, V, delta and the unclamped ASE follow."""
    C = golden_constants(fixed)
    frame = np.zeros(N_FRAME, np.int64)
    fwd = []
    for d in range(fixed.d_max_mm + 1):
        frame[1] = d
        fwd.append(int(golden.td.reward(LP.FORWARD, frame, 0, C)))
    turn, values = [], []
    for regime in (-1, 0, 1, 2):
        for follow in (0, 1):
            for sonar in range(1 << SONAR_BITS):
                if regime > 1 or sonar >= N_SONARS:
                    turn.append(0)       # unused codes
                    values.append(0)
                    continue
                value = int(turn_value(sonar, follow, regime, C.turn_ideal_toward,
                                       C.turn_ideal_away))
                values.append(value)
                turn.append(int(golden.td.reward(LP.LEFT, frame, value, C)))
    value_reward = [int(golden.td.reward(LP.LEFT, frame, v, C))
                    for v in range(TURN_VALUE_MAX + 1)]
    rewards = fwd + turn
    r_lo, r_hi = min(rewards), max(rewards)
    if r_lo < 0:
        raise ValueError("the controller stores rewards unsigned; a golden reward is negative")

    def scale(c, lo, hi):
        return min(c * lo, c * hi), max(c * lo, c * hi)
    v_lo = v_hi = None
    for c0, c1 in np.asarray(fixed.v_coef):
        a, b = scale(int(c0), r_lo, r_hi)
        c, d = scale(int(c1), r_lo, r_hi)
        v_lo = a + c if v_lo is None else min(v_lo, a + c)
        v_hi = b + d if v_hi is None else max(v_hi, b + d)
    vp_lo, vp_hi = min(v_lo, fixed.v0, 0), max(v_hi, fixed.v0, 0)
    gv_lo = mulc(v_lo, fixed.k_gamma, fixed.s_gamma)
    gv_hi = mulc(v_hi, fixed.k_gamma, fixed.s_gamma)
    d_lo, d_hi = r_lo + gv_lo - vp_hi, r_hi + gv_hi - vp_lo
    a_lo = mulc(d_lo, fixed.k_eta, fixed.s_eta)
    a_hi = fixed.ase_max + mulc(d_hi, fixed.k_eta, fixed.s_eta)
    return TdRanges(reward=(r_lo, r_hi), v=(v_lo, v_hi), v_prev=(vp_lo, vp_hi),
                    delta=(d_lo, d_hi), ase_raw=(a_lo, a_hi), forward_reward=tuple(fwd),
                    turn_reward=tuple(turn), turn_value=tuple(values),
                    value_reward=tuple(value_reward))


@dataclass(frozen=True)
class Region:
    """One state variable in the readback address space: address = region << index_bits | index.

    index: the flat (row-major) index of the golden array, except for the (L4, movement) arrays
    (index j << 2 | m) and n_in (index n << 1 | input). signed: ``rb_data`` is then the value
    sign-extended to the full ``rb_data`` width."""
    name: str
    number: int
    depth: int
    signed: bool = False
    stride: int = 1        # index = row * stride + column for 2-D golden arrays
    columns: int = 1


def _regions():
    """The readback map of `model.state.readback_regions`, numbered in its order."""
    return tuple(Region(r.name, i, r.depth, r.signed, r.stride, r.columns)
                 for i, r in enumerate(readback_regions()))


REGIONS = _regions()
REGION = {r.name: r for r in REGIONS}
INDEX_BITS = bits_for(max(r.depth for r in REGIONS) - 1)
REGION_BITS = bits_for(len(REGIONS) - 1)
RB_LATENCY = contract.RB_LATENCY


class Controller(wiring.Component):
    """The SNN controller: receptors, 110 terminals, 100 LIF neurons, growth, TD learning and the
    motor latch, one kernel tick (`model.kernel`) per ``tick`` request, bit-exact, on P lanes.

    The circuit is the blocks of `hdl.lane` and their wiring (`_core`; docs/hardware.md,
    "Blocks"): the sequencer, the memories, the three passes, the activity detector, the turn
    regime and rewards, growth, the TD arithmetic, the episode, the motor latch, the readback.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`. Every protocol variant but turn_epoch_ticks, the
        movement held until layer 1 changes (persist_l1, stop_l1) and relearning's count
        restarted on progress (relearn_progress_mm) is accepted.
    seed : int
        The controller seed: the movement orders are `movement_orders(seed, away_first=...)`
        (a ROM), as in `model.controller.GoldenController(seed=seed)`.
    clock_bits : int
        Width of the tick counter (``clock``), which wraps.
    lanes : int
        P, the number of parallel lanes (`hdl.schedule.LANES`: 1, 2, 4, 8, 16). The ports and
        the readback address map do not depend on it.

    Members
    -------
    tick : In(1)
        Request one tick (1 ms) in a cycle where ``busy`` is low; the frame inputs are sampled
        in that cycle. A request while ``busy`` is ignored and sets ``overrun``.
    d_left, d_front, d_right : In(bits_for(d_max_mm))
        Laser-region minima, whole mm; above d_max_mm they are clamped (as
        `GoldenController.encode` does).
    closest_sonar : In(4)
        0-15.
    follow : In(1)
        0 follow left, 1 right.
    busy : Out(1)
        A tick (or the INIT sweep after reset) is running.
    done : Out(1)
        One-cycle strobe: the tick's results are committed (``busy`` is low in that cycle).
    overrun : Out(1)
        Sticky until reset: a tick was requested while ``busy``.
    motor : Out(3)
        The command of the last tick (`model.blocks.motor.step`): bit 0 forward, 1 left, 2 right.
    rb_addr : In(REGION_BITS + INDEX_BITS)
        Readback address, ``region << INDEX_BITS | index`` (`REGIONS`), valid while not busy.
    rb_data : Out(rb_width)
        The addressed state variable, ``RB_LATENCY`` = 2 cycles after ``rb_addr`` (the address
        is registered, then the memories / register muxes are read).
    """

    def __init__(self, *, fixed: FixedParams, seed: int = 0, clock_bits: int = 32,
                 lanes: int = 1):
        check_fixed(fixed)
        for name, off in _VARIANTS_OFF.items():
            if getattr(fixed, name) != off(fixed):
                raise ValueError(f"the RTL does not implement this protocol variant: {name} = "
                                 f"{getattr(fixed, name)} (model.params, docs/learning.md) "
                                 f"must be {off(fixed)}")
        self._lanes = schedule.check_lanes(lanes)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        if isinstance(clock_bits, bool) or not isinstance(clock_bits, int) or clock_bits < 1:
            raise ValueError(f"clock_bits must be a positive integer, not {clock_bits!r}")
        self._fixed = fixed
        self._seed = seed
        self._clock_bits = clock_bits
        self._td = td_ranges(fixed)
        self._orders = tuple(movement_orders(seed, away_first=bool(fixed.away_first)))
        self._tables = _TABLES
        self._rb_width = self.readback_width(fixed, clock_bits)
        self._distance_bits = bits_for(fixed.d_max_mm)          # as ReceptorBank's ports
        super().__init__(contract.signature(distance_bits=self._distance_bits,
                                            rb_addr_bits=REGION_BITS + INDEX_BITS,
                                            rb_data_bits=self._rb_width))

    # -- properties ----------------------------------------------------------------------------
    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    @property
    def lanes(self) -> int:
        return self._lanes

    @property
    def seed(self) -> int:
        return self._seed

    @property
    def clock_bits(self) -> int:
        return self._clock_bits

    @property
    def rb_width(self) -> int:
        return self._rb_width

    @staticmethod
    def readback_width(fixed: FixedParams, clock_bits: int) -> int:
        """``rb_width`` of a controller of these parameters: the widest readback region."""
        return max(MEM_BITS, X_BITS, clock_bits, td_ranges(fixed).v_bits, ASE_BITS,
                   bits_for(fixed.epoch_ticks) + 1, NID.width, TID.width)

    @property
    def td(self) -> TdRanges:
        return self._td

    @property
    def orders(self) -> tuple[int, ...]:
        return self._orders

    @property
    def rb_latency(self) -> int:
        return RB_LATENCY

    @staticmethod
    def rb_address(name: str, index: int) -> int:
        r = REGION[name]
        if not 0 <= index < r.depth:
            raise ValueError(f"readback index {index} outside region {name!r} (depth {r.depth})")
        return (r.number << INDEX_BITS) | index

    # -- the circuit ---------------------------------------------------------------------------
    def elaborate(self, platform):
        m = Module()
        # The controller runs in a local domain "ctl" on the same clock, reset by a registered
        # copy of ``rst``: then no register's next state depends on a top-level input but the
        # few that sample tick and the frame (Verilator re-evaluates all logic fed by inputs on
        # every clock edge; with rst fed in directly that is all of it). Reset is one cycle late.
        m.domains.ctl = ctl = ClockDomain("ctl", local=True)
        rst_q = Signal(init=1, name="rst_q")
        m.d.sync += rst_q.eq(ResetSignal("sync"))
        m.d.comb += [ctl.clk.eq(ClockSignal("sync")), ctl.rst.eq(rst_q)]
        m.submodules.core = DomainRenamer("ctl")(self._core())
        return m

    def _core(self):
        """The blocks (`hdl.lane`) and their wiring."""
        m = Module()
        fx, td, tb, P = self._fixed, self._td, self._tables, self._lanes
        hold = has_hold(fx)
        geo = Geometry.of(fx, P, td.r_bits, td.v_bits)
        # the always-live terminals take the first slots, in index order; the first neuron
        # slots hold the always-live neurons, whose inputs are always-live terminals or none
        t_fixed = list(FIXED_TERMINALS)

        def fixed_input(k):
            return t_fixed.index(int(k)) if k >= 0 else -1
        none = slot_word(-1, -1, 0)
        slot_words = [slot_word(fixed_input(tb["n_in"][n][0]), fixed_input(tb["n_in"][n][1]), n)
                      for n in FIXED_NEURONS]
        slot_words += [none] * (N_SLOTS - len(FIXED_NEURONS))

        m.submodules.sequencer = seq = Sequencer(fixed=fx, lanes=P, clock_bits=self._clock_bits)
        m.submodules.receptors = bank = ReceptorBank(fixed=fx)
        assert bank.distance_bits == self._distance_bits
        m.submodules.memories = memories = Memories(
            geometry=geo, ase_init=fx.ase_init, t_infos=[term_info(k) for k in t_fixed],
            slot_words=slot_words, empty_word=none, t_fixed=t_fixed, n_fixed=FIXED_NEURONS)
        m.submodules.l5_pass = l5 = L5Pass(fixed=fx, geometry=geo, group_shape=seq.group_shape,
                                           base_shape=seq.base_shape)
        m.submodules.neuron_pass = neurons = NeuronPass(fixed=fx, geometry=geo,
                                                        group_shape=seq.group_shape, tables=tb)
        m.submodules.terminal_pass = terminals = TerminalPass(fixed=fx, geometry=geo,
                                                              group_shape=seq.group_shape)
        m.submodules.activity = activity = Activity(fixed=fx, lanes=P,
                                                    fixed_neurons=FIXED_NEURONS)
        m.submodules.turn_regime = regime = TurnRegime(fixed=fx)
        m.submodules.reward = reward = Reward(fixed=fx, td=td)
        m.submodules.growth = growth = Growth(
            geometry=geo, n_live=np.asarray(_INITIAL.n_live), t_live=np.asarray(_INITIAL.t_live),
            t_fixed=t_fixed, term_infos=[term_info(k) for k in range(T.N_TERMINALS)])
        m.submodules.td = tdb = TD(fixed=fx, td=td, geometry=geo)
        m.submodules.episode = episode = Episode(fixed=fx, orders=self._orders, hold=hold,
                                                 geometry=geo)
        m.submodules.motor_step = motor = Motor(fixed=fx)
        for name, client in (("l5", l5), ("neuron", neurons), ("terminal", terminals),
                             ("growth", growth), ("td", tdb), ("episode", episode)):
            join(m, client.mem, getattr(memories, name))

        # the sequencer: the controller's ports, the live counts
        for name in ("tick", "d_left", "d_front", "d_right", "closest_sonar", "follow",
                     "vetoed"):
            m.d.comb += getattr(seq, name).eq(getattr(self, name))
        m.d.comb += [seq.n_count.eq(growth.n_count), seq.t_count.eq(growth.t_count),
                     seq.c_count.eq(growth.c_count), self.busy.eq(seq.busy),
                     self.done.eq(seq.done), self.overrun.eq(seq.overrun),
                     memories.init.eq(seq.init), memories.init_addr.eq(seq.init_addr)]
        start, ctrl = seq.start, seq.ctrl
        f_d = [seq.frame_d_left, seq.frame_d_front, seq.frame_d_right]
        # receptors: advanced in the request cycle, from the frame inputs of that cycle
        m.d.comb += [bank.tick.eq(start), bank.d_left.eq(self.d_left),
                     bank.d_front.eq(self.d_front), bank.d_right.eq(self.d_right),
                     bank.closest_sonar.eq(self.closest_sonar), bank.follow.eq(self.follow)]

        # the passes
        ep_run, ep_j, ep_m = episode.ep_run, episode.ep_j, episode.ep_m
        m.d.comb += [l5.start.eq(start), l5.issue.eq(seq.l5_issue), l5.group.eq(seq.group),
                     l5.base.eq(seq.l5_base), l5.move.eq(seq.l5_move),
                     l5.connections.eq(seq.pass_connections), l5.cut.eq(episode.cut),
                     l5.complete.eq(episode.complete), l5.ep_run.eq(ep_run), l5.ep_j.eq(ep_j),
                     l5.ep_m.eq(ep_m)]
        m.d.comb += [neurons.start.eq(start), neurons.issue.eq(seq.n_issue),
                     neurons.group.eq(seq.group), neurons.neurons.eq(seq.pass_neurons)]
        m.d.comb += [neurons.current[k].eq(l5.current[k]) for k in range(N_MOVES)]
        m.d.comb += [terminals.start.eq(start), terminals.spk_out.eq(activity.spk_out),
                     terminals.receptor_spikes.eq(bank.spikes), terminals.issue.eq(seq.t_issue),
                     terminals.group.eq(seq.group), terminals.terminals.eq(seq.pass_terminals)]
        for i in range(P):
            connect(m, neurons.candidates[i], activity.candidates[i])
        spk = neurons.spk
        m.d.comb += [activity.start.eq(start), activity.gate.eq(ctrl[0]), activity.spk.eq(spk)]

        # the control steps
        wire_control_steps(m, fx, regime=regime, reward=reward, growth=growth, td=tdb,
                           episode=episode, motor=motor, frame=f_d, sonar=seq.frame_sonar,
                           follow=seq.frame_follow, vetoed=seq.frame_vetoed,
                           active=activity.active_now, spk=spk,
                           spk_out=activity.spk_out, ctrl=ctrl, start=start)
        m.d.comb += self.motor.eq(motor.motor)

        # the readback port (the memories' while idle)
        hold_fields = tuple(k for k in ("winner", "regime", "ticks", "out", "value")
                            if hasattr(episode, f"hold_{k}"))
        state = {"phase": bank.phase, "clock": seq.clock, "t_live": growth.t_live,
                 "n_live": growth.n_live, "spk_out": activity.spk_out,
                 "active": activity.active, "map2": growth.map2, "map3": growth.map3,
                 "cnt2": growth.cnt2, "cnt3": growth.cnt3, "l5_conn": growth.l5_conn}
        state.update({k: getattr(episode, k) for k in (
            "complete", "epoch", "cut", "ep_run", "ep_j", "ep_m", "ep_t", "ep_chg", "ep_l1")})
        state.update({k: getattr(motor, k) for k in ("motor_latch", "motor_win", "motor_fired")})
        state.update({f"hold_{k}": getattr(episode, f"hold_{k}") for k in hold_fields})
        m.submodules.readback = readback = Readback(
            fixed=fx, geometry=geo, regions=REGION, index_bits=INDEX_BITS,
            region_bits=REGION_BITS, width=self._rb_width, td=td, tables=tb, orders=self._orders,
            hold=hold_fields, ep_fields=len(EP_FIELDS),
            shapes={k: v.shape() for k, v in state.items()})
        join(m, readback.mem, memories.readback)
        m.d.comb += [readback.rb_addr.eq(self.rb_addr), readback.idle.eq(seq.idle),
                     self.rb_data.eq(readback.rb_data)]
        m.d.comb += [getattr(readback, k).eq(v) for k, v in state.items()]
        return m
