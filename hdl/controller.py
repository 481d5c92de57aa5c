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
`model.blocks.selforg.movement_orders(seed, 36)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from amaranth.hdl import (Array, Cat, ClockDomain, ClockSignal, Const, DomainRenamer, Module, Mux,
                          ResetSignal, Signal, signed)
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from model import golden
from model import topology as T
from model.blocks import learning as LP
from model.blocks.receptors import TURN_VALUE_MAX, turn_value
from model.blocks.selforg import movement_orders
from model.controller import golden_constants, initial_state, new_hold
from model.fixed import ASE_BITS, MEM_BITS, ONE, TD_ONE, FixedParams, mulc
from model.frame import N_SONARS

from . import schedule
from .consts import bits_for, check_fixed, class_column, mulc_const, rom
from .neuron import GateInput, Layer5Input, MembraneUnit, input_bound, input_from_y
from .receptors import ReceptorBank
from .synapse import U_BITS, X_BITS, Y_BITS, SynapseUnit

__all__ = ["Controller", "Region", "REGIONS", "REGION", "RB_LATENCY", "td_ranges", "signed_bits",
           "has_hold"]

N_MOVES = len(T.L5_NAMES)                       # forward, left, right
NEURON_BITS = bits_for(T.N_NEURONS - 1)
TERM_BITS = bits_for(T.N_TERMINALS - 1)
NID = signed(NEURON_BITS + 1)                   # a neuron index or -1 (none)
TID = signed(TERM_BITS + 1)                     # a terminal index or -1
J_BITS = bits_for(T.N_L4 - 1)
M_BITS = bits_for(N_MOVES - 1)
N_SLOTS = T.N_NEURONS                           # neuron slots
assert T.L5_BASE + N_MOVES == T.N_NEURONS
NO_CLUSTER = T.N_CLUSTERS                       # cluster ROM value of the layer-5 neurons
CLUSTER_BITS = bits_for(NO_CLUSTER)
N_L1_CLUSTERS = len(T.L1_CLUSTERS)
SONAR_BITS = bits_for(N_SONARS - 1)
EP_FIELDS = ("running", "l4", "movement", "tick", "changed") + tuple(
    f"l1_{T.CLUSTERS[c][0]}" for c in T.L1_CLUSTERS)      # model.blocks.learning: S.ep


# the golden state after reset: its live items are the always-live ones (the first slots)
_INITIAL = initial_state(np.int64, ONE, 0)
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
                 "stop_l1": lambda fx: 0}


def has_hold(fixed: FixedParams) -> bool:
    """Whether the controller holds the variants' state H (`model.controller.new_hold`: the
    layer-4 winners, their hold counters, the latched turn regime, the time out of the target
    distance, the turn value at the movement's start) and its readback region ``hold``: when a
    variant that reads H is on."""
    return bool(fixed.start_hold_ticks or fixed.regime_from_start or fixed.relearn_ticks
                or fixed.turn_from_start)


def signed_bits(lo: int, hi: int) -> int:
    """Width of a two's-complement value holding lo..hi."""
    b = 1
    while not (-(1 << (b - 1)) <= lo and hi < (1 << (b - 1))):
        b += 1
    return b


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
    frame = np.zeros(5, np.int64)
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
                value = int(turn_value(sonar, follow, regime, C.turn_ideal_offset))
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
    spec = [
        ("rec_phase", 5, False, 1, 1),
        ("tx", T.N_TERMINALS, False, 1, 1), ("ty", T.N_TERMINALS, False, 1, 1),
        ("tu", T.N_TERMINALS, False, 1, 1), ("t_live", T.N_TERMINALS, False, 1, 1),
        ("t_src", T.N_TERMINALS, True, 1, 1), ("t_cls", T.N_TERMINALS, False, 1, 1),
        ("nv", T.N_NEURONS, False, 1, 1), ("nref", T.N_NEURONS, False, 1, 1),
        ("n_live", T.N_NEURONS, False, 1, 1), ("n_in", 2 * T.N_NEURONS, True, 2, 2),
        ("n_cls", T.N_NEURONS, False, 1, 1), ("spk_out", T.N_NEURONS, False, 1, 1),
        ("act", T.N_NEURONS, False, 1, 1), ("active", T.N_CLUSTERS, True, 1, 1),
        ("map2", 2 * T.N_L2, True, 1, 1), ("cnt2", 2, False, 1, 1),
        ("map3", 2 * T.N_L3, True, 1, 1), ("cnt3", 2, False, 1, 1),
        ("l5_conn", T.N_L4, False, 1, 1), ("complete", T.N_L4, False, 1, 1),
        ("order", T.N_L4, False, 1, 1),
        ("ase", 4 * T.N_L4, False, 4, N_MOVES), ("epoch", 4 * T.N_L4, False, 4, N_MOVES),
        ("cut", 4 * T.N_L4, False, 4, N_MOVES), ("r_prev", 4 * T.N_L4, False, 4, N_MOVES),
        ("v_prev", 4 * T.N_L4, True, 4, N_MOVES),
        ("ep", len(EP_FIELDS), True, 1, 1), ("motor", 3, False, 1, 1), ("clock", 1, False, 1, 1),
        ("hold", len(new_hold()), True, 1, 1),       # decoded only when `has_hold`
    ]
    return tuple(Region(name, i, depth, sg, stride, cols)
                 for i, (name, depth, sg, stride, cols) in enumerate(spec))


REGIONS = _regions()
REGION = {r.name: r for r in REGIONS}
INDEX_BITS = bits_for(max(r.depth for r in REGIONS) - 1)
REGION_BITS = bits_for(len(REGIONS) - 1)
RB_LATENCY = 2


def _pick(items, index):
    """items[index] for a Value index, as a multiplexer. (A variable ``word_select`` with a
    stride that is not a power of two is a multiplication by the stride, which synthesis maps to
    a DSP block.)"""
    return Array(items)[index]


def _fields(word, width: int, n: int) -> list:
    return [word.word_select(k, width) for k in range(n)]


def _mul_const(v, c: int):
    """v * c for a small integer constant, as shifts and adds of c's binary digits."""
    if c == 0:
        return Const(0)
    terms = [v << i for i in range(abs(c).bit_length()) if (abs(c) >> i) & 1]
    acc = terms[0]
    for t in terms[1:]:
        acc = acc + t
    return -acc if c < 0 else acc


def _mulc(v, k: int, s: int, max_adds: int = 3):
    """`model.fixed.mulc(v, k, s)`; with shifts and adds when k has few one bits."""
    if bin(k).count("1") <= max_adds + 1:
        return (_mul_const(v, k) + (1 << (s - 1))) >> s
    return mulc_const(v, k, s)


def _bits(values) -> int:
    """A bit vector constant, bit i = values[i]."""
    return sum(1 << i for i, v in enumerate(values) if v)


class Controller(wiring.Component):
    """The SNN controller: receptors, 110 terminals, 100 LIF neurons, growth, TD learning and the
    motor latch, one kernel tick (`model.kernel`) per ``tick`` request, bit-exact, on P lanes.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`. Every protocol variant but turn_epoch_ticks and the
        movement held until layer 1 changes (persist_l1, stop_l1) is accepted.
    seed : int
        The controller seed: the movement orders are `movement_orders(seed, 36)` (a ROM), as in
        `model.controller.GoldenController(seed=seed)`.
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
        self._orders = tuple(movement_orders(seed, T.N_L4))
        self._tables = _TABLES
        self._rb_width = max(MEM_BITS, X_BITS, clock_bits, self._td.v_bits, ASE_BITS,
                             bits_for(fixed.epoch_ticks) + 1, NID.width, TID.width)
        self._distance_bits = bits_for(fixed.d_max_mm)          # as ReceptorBank's ports
        super().__init__({
            "tick": In(1),
            "d_left": In(self._distance_bits), "d_front": In(self._distance_bits),
            "d_right": In(self._distance_bits),
            "closest_sonar": In(SONAR_BITS), "follow": In(1),
            "busy": Out(1), "done": Out(1), "overrun": Out(1), "motor": Out(N_MOVES),
            "rb_addr": In(REGION_BITS + INDEX_BITS), "rb_data": Out(self._rb_width),
        })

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
        m = Module()
        fx = self._fixed
        td = self._td
        tb = self._tables
        P = self._lanes
        lg = P.bit_length() - 1
        n_cls = [int(v) for v in tb["n_cls"]]
        cls_bits = bits_for(len(class_column(fx, "theta")) - 1)
        ep_t_bits = bits_for(fx.epoch_ticks)
        epoch_bits = bits_for(fx.epochs)
        act_bits = bits_for(fx.act_max)
        ref_bits = bits_for(fx.refractory)
        cur_bits = bits_for(input_bound(fx))
        r_bits, v_bits = td.r_bits, td.v_bits
        win_bits = bits_for(fx.motor_window)

        m.submodules.receptors = bank = ReceptorBank(fixed=fx)
        assert bank.distance_bits == self._distance_bits
        t_depth, n_depth = -(-T.N_TERMINALS // P), -(-N_SLOTS // P)
        a_depth = -(-N_MOVES * T.N_L4 // P)
        t_abits, n_abits = bits_for(t_depth - 1), bits_for(n_depth - 1)
        syn = [SynapseUnit(fixed=fx, tag_width=t_abits) for _ in range(P)]
        mem = [MembraneUnit(fixed=fx, current_width=cur_bits,
                            tag_width=NEURON_BITS + act_bits + n_abits) for _ in range(P)]
        gate = [GateInput(fixed=fx) for _ in range(P)]
        l5in = [Layer5Input(fixed=fx) for _ in range(P)]
        for i in range(P):
            m.submodules[f"synapse_{i}"] = syn[i]
            m.submodules[f"membrane_{i}"] = mem[i]
            m.submodules[f"gate_{i}"] = gate[i]
            m.submodules[f"l5in_{i}"] = l5in[i]

        # ---- memories: terminal and neuron state by slot, bank = slot mod P -------------------
        n_live0, t_live0 = np.asarray(_INITIAL.n_live), np.asarray(_INITIAL.t_live)
        # the always-live terminals take the first slots, in index order
        t_fixed = list(FIXED_TERMINALS)
        # neuron slot words (`slot_word`); the first slots hold the always-live neurons, whose
        # inputs are always-live terminals or none
        nw_bits = 2 * TID.width + NEURON_BITS

        def fixed_input(k):
            return t_fixed.index(int(k)) if k >= 0 else -1
        none = slot_word(-1, -1, 0)
        slot_words = [slot_word(fixed_input(tb["n_in"][n][0]), fixed_input(tb["n_in"][n][1]), n)
                      for n in FIXED_NEURONS]
        slot_words += [none] * (N_SLOTS - len(FIXED_NEURONS))
        # terminal info words (`term_info`) by slot: the fixed terminals' from the start, a grown
        # terminal's written when it takes its slot
        ti_bits = 1 + NEURON_BITS + cls_bits
        t_infos = [term_info(k) for k in t_fixed]
        mems = {}
        for i in range(P):
            infos = t_infos[i::P]
            mems[f"ti_{i}"] = Memory(shape=ti_bits, depth=t_depth,
                                     init=infos + [0] * (t_depth - len(infos)))
            mems[f"tx_{i}"] = Memory(shape=X_BITS, depth=t_depth, init=[ONE] * t_depth)
            mems[f"ty_{i}"] = Memory(shape=Y_BITS, depth=t_depth, init=[])
            mems[f"tu_{i}"] = Memory(shape=U_BITS, depth=t_depth, init=[])
            mems[f"nv_{i}"] = Memory(shape=MEM_BITS, depth=n_depth, init=[])
            mems[f"nref_{i}"] = Memory(shape=ref_bits, depth=n_depth, init=[])
            mems[f"act_{i}"] = Memory(shape=act_bits, depth=n_depth, init=[])
            words = slot_words[i::P]
            mems[f"nw_{i}"] = Memory(shape=nw_bits, depth=n_depth,
                                     init=words + [none] * (n_depth - len(words)))
        # y of the terminal slots, replicated: copy (r, b) of bank b serves reader r (lane r // 2:
        # its first neuron input or its layer-5 terminal, r even; its second input, r odd), so
        # the 2 P reads of a cycle may hit any banks; every copy of bank b is written by lane b
        for r in range(2 * P):
            for b in range(P):
                mems[f"y{r}_{b}"] = Memory(shape=Y_BITS, depth=t_depth, init=[])
        # layer-4 -> layer-5 efficacy by item 3 l + m (connection slot l, movement m), bank =
        # item mod P: the L5 pass reads bank i at its group address in lane i. Every word starts
        # at ase_init (connect_layer5's value: a connection slot is taken once, so no write)
        for b in range(P):
            mems[f"ase_{b}"] = Memory(shape=ASE_BITS, depth=a_depth, init=[fx.ase_init] * a_depth)
        mems["r_prev"] = Memory(shape=N_MOVES * r_bits, depth=T.N_L4, init=[])
        mems["v_prev"] = Memory(shape=N_MOVES * v_bits, depth=T.N_L4, init=[])
        for name, mm in mems.items():
            m.submodules[name] = mm
        rd = {name: mm.read_port() for name, mm in mems.items()}
        wr = {name: mm.write_port() for name, mm in mems.items() if name[:1] != "r"
              and name[:1] != "v"}
        for name, g in (("r_prev", r_bits), ("v_prev", v_bits)):
            wr[name] = mems[name].write_port(granularity=g)

        # ---- registers (the golden state arrays not in memories) ------------------------------
        spk = Signal(T.N_NEURONS, name="spk")               # this tick's raw spikes
        spk_out = Signal(T.N_NEURONS, name="spk_out")       # gated spikes (terminals' input)
        spk_prev = Signal(T.N_NEURONS, name="spk_prev")     # spk_out at the start of the tick
        n_live = Signal(T.N_NEURONS, name="n_live", init=_bits(n_live0))
        t_live = Signal(T.N_TERMINALS, name="t_live", init=_bits(t_live0))
        # slot maps: live items in slot order (neurons: in the nw words), counts, inverses
        n_count = Signal(range(N_SLOTS + 1), name="n_count", init=len(FIXED_NEURONS))
        t_count = Signal(range(T.N_TERMINALS + 1), name="t_count", init=len(t_fixed))
        c_count = Signal(range(T.N_L4 + 1), name="c_count")
        # the slot maps (terminal of a slot, slot of a terminal, slot of a neuron): memories read
        # asynchronously (distributed RAM), written one entry a cycle when an item takes its
        # slot; every entry is written before it is read, so the INIT sweep leaves them alone
        maps = {
            "t_slot": Memory(shape=TERM_BITS, depth=T.N_TERMINALS,
                             init=t_fixed + [0] * (T.N_TERMINALS - len(t_fixed))),
            "t_slot_of": Memory(shape=TERM_BITS, depth=T.N_TERMINALS,
                                init=[t_fixed.index(k) if k in t_fixed else 0
                                      for k in range(T.N_TERMINALS)]),
            "n_slot_of": Memory(shape=NEURON_BITS, depth=N_SLOTS,
                                init=[FIXED_NEURONS.index(n) if n in FIXED_NEURONS else 0
                                      for n in range(N_SLOTS)]),
            # layer-5 connections: the layer-4 neuron and the terminal slot of each connection
            # slot, the connection slot of each layer-4 neuron
            "c_slot": Memory(shape=J_BITS, depth=T.N_L4, init=[]),
            "c_terminal_slot": Memory(shape=TERM_BITS, depth=T.N_L4, init=[]),
            "connection_slot_of": Memory(shape=J_BITS, depth=T.N_L4, init=[]),
        }
        for name, mm in maps.items():
            m.submodules[name] = mm
        map_wr = {name: mm.write_port() for name, mm in maps.items()}
        # the three layer-5 neurons (the last items of every neuron pass, in any lane)
        active = Signal(data.ArrayLayout(NID, T.N_CLUSTERS), name="active",
                        init=[-1] * T.N_CLUSTERS)
        best_a = Signal(data.ArrayLayout(act_bits, T.N_CLUSTERS), name="argmax_trace")
        map2_shape = signed(bits_for(T.N_L2 - 1) + 1)
        map3_shape = signed(bits_for(T.N_L3 - 1) + 1)
        map2 = Signal(data.ArrayLayout(map2_shape, 2 * T.N_L2), name="map2",
                      init=[-1] * (2 * T.N_L2))
        map3 = Signal(data.ArrayLayout(map3_shape, 2 * T.N_L3), name="map3",
                      init=[-1] * (2 * T.N_L3))
        cnt2 = Signal(data.ArrayLayout(bits_for(T.N_L2), 2), name="cnt2")
        cnt3 = Signal(data.ArrayLayout(bits_for(T.N_L3), 2), name="cnt3")
        l5_conn = Signal(T.N_L4, name="l5_conn")
        complete = Signal(T.N_L4, name="complete")
        epoch = Signal(data.ArrayLayout(data.ArrayLayout(epoch_bits, N_MOVES), T.N_L4),
                       name="epoch")
        cut = Signal(data.ArrayLayout(data.ArrayLayout(1, N_MOVES), T.N_L4), name="cut")
        # (j, m) access by Value indices: multiplexers / decoders
        epoch_at = Array(Array(epoch[j][k] for k in range(N_MOVES)) for j in range(T.N_L4))
        cut_at = Array(Array(cut[j][k] for k in range(N_MOVES)) for j in range(T.N_L4))
        epoch_row = Array(epoch.as_value().word_select(j, epoch_bits * N_MOVES)
                          for j in range(T.N_L4))
        cut_row = Array(cut.as_value().word_select(j, N_MOVES) for j in range(T.N_L4))
        ep_run = Signal(name="ep_run")
        ep_j = Signal(J_BITS, name="ep_j")
        ep_m = Signal(M_BITS, name="ep_m")
        ep_l = Signal(J_BITS, name="ep_connection_slot")        # the connection slot of ep_j
        ep_t = Signal(ep_t_bits, name="ep_t")
        ep_chg = Signal(name="ep_chg")
        ep_l1 = Signal(data.ArrayLayout(NID, N_L1_CLUSTERS), name="ep_l1")
        motor_latch = Signal(N_MOVES, name="motor_latch")      # S.motor[0]
        motor_win = Signal(win_bits, name="motor_win")          # S.motor[1]
        motor_fired = Signal(N_MOVES, name="motor_fired")      # S.motor[2]
        clock = Signal(self._clock_bits, name="clock")
        # the frame of the running tick
        f_d = [Signal(self._distance_bits, name=f"frame_{n}")
               for n in ("d_left", "d_front", "d_right")]
        f_sonar = Signal(SONAR_BITS, name="frame_sonar")
        f_follow = Signal(name="frame_follow")
        acc = [Signal(cur_bits, name=f"l5_current_{T.L5_NAMES[k]}") for k in range(N_MOVES)]
        # the protocol variants' state H (model.blocks.learning.HOLD_*), when a variant reads it
        hold = {}
        if has_hold(fx):
            hold["winner"] = Signal(data.ArrayLayout(NID, 2), name="hold_winner", init=[-1, -1])
            hold["regime"] = Signal(2, name="hold_regime", init=1)     # turn_regime + 1
            if fx.start_hold_ticks:
                hold["ticks"] = Signal(data.ArrayLayout(bits_for(fx.start_hold_ticks), 2),
                                       name="hold_ticks")
            if fx.relearn_ticks:
                hold["out"] = Signal(range(fx.relearn_ticks + 1), name="hold_out")
            if fx.turn_from_start:
                hold["value"] = Signal(3, name="hold_value")     # (13)'s value at the start

        # ---- sequencing ------------------------------------------------------------------------
        init_addr = Signal(range(schedule.init_cycles(P) + 1), name="init_addr")
        grp = Signal(range(max(t_depth, n_depth, -(-N_MOVES * T.N_L4 // P)) + 1), name="group")
        last_grp = Signal.like(grp, name="last_group")
        n_tot = Signal(range(T.N_NEURONS + 1), name="pass_neurons")     # start-of-tick counts
        t_tot = Signal.like(t_count, name="pass_terminals")
        c_tot = Signal.like(c_count, name="pass_connections")
        l5_base = Signal(range(T.N_L4 + P), name="l5_connection")     # item g P = 3 L + M
        l5_mv = Signal(M_BITS, name="l5_movement")
        l5_issue = Signal(name="l5_issue")
        n_issue = Signal(name="n_issue")
        t_issue = Signal(name="t_issue")
        in_init = Signal(name="in_init")
        idle = Signal(name="idle")
        ctl_sr = Signal(schedule.CONTROL_START + schedule.CONTROL_CYCLES - 1, name="ctl_sr")
        ctrl = Signal(schedule.CONTROL_CYCLES, name="ctrl")   # one-hot control step
        m.d.comb += ctrl.eq(ctl_sr[schedule.CONTROL_START - 1:])
        t_sr = Signal(schedule.TERMINAL_DRAIN, name="t_sr")
        ctl_fin = Signal(name="ctl_finished")
        t_fin = Signal(name="t_finished")
        m.d.sync += [ctl_sr.eq(ctl_sr << 1), t_sr.eq(t_sr << 1)]

        def groups(items):
            return (items + (P - 1)) >> lg

        m.d.comb += self.busy.eq(~idle)
        m.d.sync += self.done.eq(0)
        with m.If(self.tick & ~idle):
            m.d.sync += self.overrun.eq(1)

        with m.FSM(init="INIT"):
            with m.State("INIT"):
                m.d.comb += in_init.eq(1)
                m.d.sync += init_addr.eq(init_addr + 1)
                with m.If(init_addr == schedule.init_cycles(P) - 1):
                    m.next = "IDLE"
            with m.State("IDLE"):
                m.d.comb += idle.eq(1)
                with m.If(self.tick):
                    for reg, port in zip(f_d, (self.d_left, self.d_front, self.d_right)):
                        m.d.sync += reg.eq(Mux(port > fx.d_max_mm, fx.d_max_mm, port))
                    m.d.sync += [f_sonar.eq(self.closest_sonar), f_follow.eq(self.follow),
                                 l5_base.eq(0), l5_mv.eq(0), grp.eq(0), spk_prev.eq(spk_out),
                                 n_tot.eq(n_count),
                                 t_tot.eq(t_count), c_tot.eq(c_count), spk.eq(0),
                                 active.as_value().eq((1 << len(active.as_value())) - 1),
                                 best_a.as_value().eq(0), ctl_fin.eq(0), t_fin.eq(0)]
                    m.d.sync += [a.eq(0) for a in acc]
                    with m.If(c_count != 0):
                        m.d.sync += last_grp.eq(groups(c_count * N_MOVES) - 1)
                        m.next = "L5"
                    with m.Else():
                        m.d.sync += last_grp.eq(groups(n_count) - 1)
                        m.next = "NEURON"
            with m.State("L5"):
                m.d.comb += l5_issue.eq(1)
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
                m.d.comb += n_issue.eq(1)
                m.d.sync += grp.eq(grp + 1)
                with m.If(grp == last_grp):
                    m.d.sync += [grp.eq(0), last_grp.eq(groups(t_tot) - 1), ctl_sr[0].eq(1)]
                    m.next = "TERMINAL"
            with m.State("TERMINAL"):
                m.d.comb += t_issue.eq(1)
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

        # receptors: advanced in the request cycle, from the frame inputs of that cycle
        m.d.comb += [bank.tick.eq(idle & self.tick), bank.d_left.eq(self.d_left),
                     bank.d_front.eq(self.d_front), bank.d_right.eq(self.d_right),
                     bank.closest_sonar.eq(self.closest_sonar), bank.follow.eq(self.follow)]

        # ---- readback address decode (used by the read ports while idle) ---------------------
        # registered first: the address decode and the read muxes then depend on registers only
        # (a simulator re-evaluates logic fed by top-level inputs on every clock edge)
        rb_addr_q = Signal.like(self.rb_addr, name="rb_addr_q")
        m.d.sync += rb_addr_q.eq(self.rb_addr)
        rb_index = rb_addr_q[:INDEX_BITS]
        rb_region = rb_addr_q[INDEX_BITS:]

        def y_read(r, slot, en):
            """Reader r of the replicated y: in a cycle where en, address every bank's copy with
            slot // P; returns the data of the slot's bank (the next cycle)."""
            bank_q = Signal(max(lg, 1), name=f"y{r}_bank_q")
            with m.If(en):
                m.d.comb += [rd[f"y{r}_{b}"].addr.eq(slot >> lg) for b in range(P)]
                if lg:
                    m.d.sync += bank_q.eq(slot[:lg])
            return Array(rd[f"y{r}_{b}"].data for b in range(P))[bank_q]

        # ---- L5 pass: layer-5 input currents ---------------------------------------------------
        # lane i takes item g P + i = 3 (l5_base + d) + mv' of connection slot l5_base + d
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
            j_port = maps["c_slot"].read_port(domain="comb")
            t_port = maps["c_terminal_slot"].read_port(domain="comb")
            m.d.comb += [j_port.addr.eq(cs[:J_BITS]), t_port.addr.eq(cs[:J_BITS]),
                         j.eq(j_port.data)]
            # transmit mask from the start-of-tick state (learning.transmit_mask)
            tmask = Signal(name=f"l5_{i}_transmit")
            m.d.comb += tmask.eq(~cut_at[j][mv] & (complete.bit_select(j, 1)
                                                   | (ep_run & (ep_j == j) & (ep_m == mv))))
            s1 = dict(valid=Signal(name=f"l5_{i}_s1_valid"), y=Signal(Y_BITS, name=f"l5_{i}_s1_y"),
                      ase=Signal(ASE_BITS, name=f"l5_{i}_s1_ase"),
                      m=Signal(M_BITS, name=f"l5_{i}_s1_m"), mask=Signal(name=f"l5_{i}_s1_mask"))
            # y of the connection's layer-5 terminal (reader 2 i), ASE of item g P + i (bank i)
            m.d.comb += s1["y"].eq(y_read(2 * i, t_port.data, l5_issue))
            with m.If(l5_issue):
                m.d.comb += rd[f"ase_{i}"].addr.eq(grp)
            m.d.comb += s1["ase"].eq(rd[f"ase_{i}"].data)
            m.d.sync += [s1["valid"].eq(l5_issue & (cs < c_tot)), s1["m"].eq(mv),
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

        # ---- NEURON pass --------------------------------------------------------------------
        # lane i, group g: slot g P + i (bank i, address g). s1 slot word; s2 y; s2..s4
        # GateInput; s3 v/ref/act read; s4..s7 MembraneUnit; s7 write-back, spike, argmax
        # candidate. The layer-5 neurons are slots 0-2: their input sums are complete L5_DRAIN
        # cycles after the last L5 group, before the membrane stage of the first neuron group
        n_cluster = [int(c) if c >= 0 else NO_CLUSTER for c in tb["n_cluster"]]
        cand = []
        for i in range(P):
            pos = Signal(range(T.N_NEURONS + P), name=f"n_{i}_s0_pos")
            m.d.comb += pos.eq(Cat(Const(i, lg), grp) if lg else grp)
            ns = [dict(valid=Signal(name=f"n_{i}_s{st}_valid"),
                       g=Signal(n_abits, name=f"n_{i}_s{st}_g")) for st in range(5)]
            m.d.sync += [ns[1]["valid"].eq(n_issue & (pos < n_tot)), ns[1]["g"].eq(grp)]
            for a, b in zip(ns[1:], ns[2:]):
                m.d.sync += [b[k].eq(a[k]) for k in a]
            word = rd[f"nw_{i}"].data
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
            m.d.comb += [y0.eq(y_read(2 * i, Mux(in0 >= 0, in0, 0), ns[1]["valid"])),
                         y1.eq(y_read(2 * i + 1, Mux(in1 >= 0, in1, 0), ns[1]["valid"]))]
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
            with m.If(n_issue):
                m.d.comb += rd[f"nw_{i}"].addr.eq(grp)
            with m.If(ns[3]["valid"]):
                m.d.comb += [rd[f"{name}_{i}"].addr.eq(ns[3]["g"]) for name in ("nv", "nref", "act")]
            m.d.comb += [mem[i].i_valid.eq(s4["valid"]), mem[i].i_v.eq(rd[f"nv_{i}"].data),
                         mem[i].i_ref.eq(rd[f"nref_{i}"].data), mem[i].i_current.eq(current),
                         mem[i].i_cls.eq(rom(m, n4, n_cls, name=f"n_{i}_s4_cls", width=cls_bits)),
                         mem[i].i_tag.eq(Cat(n4, rd[f"act_{i}"].data, s4["g"]))]
            # write-back, trace (activity.update_trace), raw spike
            tag = mem[i].o_tag
            n7 = tag[:NEURON_BITS]
            a_old = tag[NEURON_BITS:NEURON_BITS + act_bits]
            g7 = tag[NEURON_BITS + act_bits:]
            a_dec = Signal(act_bits, name=f"n_{i}_s7_decayed")
            m.d.comb += a_dec.eq(a_old - ((a_old + (1 << fx.act_shift) - 1) >> fx.act_shift))
            a_inc = Signal(act_bits + 1, name=f"n_{i}_s7_inc")
            m.d.comb += a_inc.eq(a_dec + fx.act_inc)
            a_new = Signal(act_bits, name=f"n_{i}_s7_trace")
            m.d.comb += a_new.eq(Mux(mem[i].o_fired, Mux(a_inc > fx.act_max, fx.act_max, a_inc),
                                     a_dec))
            m.d.comb += [wr[f"nv_{i}"].data.eq(mem[i].o_v), wr[f"nref_{i}"].data.eq(mem[i].o_ref),
                         wr[f"act_{i}"].data.eq(a_new)]
            for name in ("nv", "nref", "act"):
                m.d.comb += [wr[f"{name}_{i}"].addr.eq(g7),
                             wr[f"{name}_{i}"].en.eq(mem[i].o_valid)]
            with m.If(mem[i].o_valid & mem[i].o_fired):
                m.d.sync += spk.bit_select(n7, 1).eq(1)
            c7 = rom(m, n7, n_cluster, name=f"n_{i}_s7_cluster", width=CLUSTER_BITS)
            cand.append((mem[i].o_valid & (c7 != NO_CLUSTER), c7, a_new, n7))
        # per-cluster argmax of the traces (activity.find_active): the largest trace above 0,
        # the lowest index among equal ones. Within a cluster slot order is index order (the
        # fixed neurons take their slots in index order; a grown neuron's index is its layer's
        # base plus the count grown before it, and it takes a slot after all of theirs), and
        # the candidates arrive in slot order (group by group, lane order within a group), so
        # among equal traces the first is the lowest index: a strict > decides. A lane takes
        # part only in the clusters whose members can be in it (a fixed neuron's lane is fixed).
        any_cand = Cat(*[ok for ok, _, _, _ in cand]).any()
        for c in range(T.N_CLUSTERS):
            _, base, size = T.CLUSTERS[c]
            members = range(base, base + size)
            if all(n in FIXED_NEURONS for n in members):
                in_lanes = {FIXED_NEURONS.index(n) % P for n in members}
            else:
                in_lanes = set(range(P))
            b_a, b_n = best_a[c], active[c]
            for i, (ok, c7, a, n) in enumerate(cand):
                if i not in in_lanes:
                    continue
                better = ok & (c7 == c) & (a > b_a)
                # one signal per step: the expression would otherwise grow 3^P
                nb_a = Signal(act_bits, name=f"argmax_{c}_{i}_trace")
                nb_n = Signal(NID, name=f"argmax_{c}_{i}_neuron")
                m.d.comb += [nb_a.eq(Mux(better, a, b_a)), nb_n.eq(Mux(better, n, b_n))]
                b_a, b_n = nb_a, nb_n
            with m.If(any_cand):
                m.d.sync += [best_a[c].eq(b_a), active[c].eq(b_n)]
        # the active neurons the control steps see (activity.find_active's result)
        active_now = [active[c] for c in range(T.N_CLUSTERS)]
        if fx.act_hysteresis:
            # hysteresis: the incumbent (last tick's active neuron, latched at the request, and
            # its new trace) stays unless the argmax beats it by act_hysteresis or more; the
            # result is written back into ``active`` in CTRL0. The trace is stored plus
            # act_hysteresis (added as it is caught), so that the sum is off the path from the
            # argmax result through the control steps (the board's critical path)
            inc = Signal(data.ArrayLayout(NID, T.N_CLUSTERS), name="incumbent",
                         init=[-1] * T.N_CLUSTERS)
            inc_ah = Signal(data.ArrayLayout(act_bits + 1, T.N_CLUSTERS),
                            name="incumbent_trace_plus_hysteresis",
                            init=[fx.act_hysteresis] * T.N_CLUSTERS)
            with m.If(idle & self.tick):
                m.d.sync += inc.eq(active)
            active_now = []
            for c in range(T.N_CLUSTERS):
                for ok, c7, a, n in cand:
                    with m.If(ok & (c7 == c) & (n == inc[c])):
                        m.d.sync += inc_ah[c].eq(a + fx.act_hysteresis)
                keep = ((active[c] != inc[c]) & (inc[c] >= 0) & (inc_ah[c] > fx.act_hysteresis)
                        & (best_a[c] < inc_ah[c]))
                now = Signal(NID, name=f"active_{c}_now")
                m.d.comb += now.eq(Mux(keep, inc[c], active[c]))
                active_now.append(now)
                with m.If(ctrl[0]):
                    m.d.sync += active[c].eq(now)

        # ---- TERMINAL pass --------------------------------------------------------------------
        # lane i, group g: slot g P + i (bank i, address g); spike = the receptor spike of this
        # tick or last tick's gated spike of the source neuron (spk_prev)
        rec_bits = bits_for(len(T.RECEPTORS) - 1)
        for i in range(P):
            pos = Signal(range(T.N_TERMINALS + P), name=f"t_{i}_s0_slot")
            m.d.comb += pos.eq(Cat(Const(i, lg), grp) if lg else grp)
            ts1 = dict(valid=Signal(name=f"t_{i}_s1_valid"), g=Signal(t_abits, name=f"t_{i}_s1_g"))
            m.d.sync += [ts1["valid"].eq(t_issue & (pos < t_tot)), ts1["g"].eq(grp)]
            info = rd[f"ti_{i}"].data
            src = info[1:1 + NEURON_BITS]
            sp1 = Signal(name=f"t_{i}_s1_spike")
            m.d.comb += sp1.eq(Mux(info[0], bank.spikes.bit_select(src[:rec_bits], 1),
                                   spk_prev.bit_select(src, 1)))
            ts1.update(sp=sp1, cls=info[1 + NEURON_BITS:])
            m.d.comb += [syn[i].i_valid.eq(ts1["valid"]), syn[i].i_x.eq(rd[f"tx_{i}"].data),
                         syn[i].i_y.eq(rd[f"ty_{i}"].data), syn[i].i_u.eq(rd[f"tu_{i}"].data),
                         syn[i].i_sp.eq(ts1["sp"]), syn[i].i_cls.eq(ts1["cls"]),
                         syn[i].i_tag.eq(ts1["g"])]
            with m.If(t_issue):
                m.d.comb += [rd[f"{name}_{i}"].addr.eq(grp) for name in ("tx", "ty", "tu", "ti")]
            m.d.comb += [wr[f"tx_{i}"].data.eq(syn[i].o_x), wr[f"ty_{i}"].data.eq(syn[i].o_y),
                         wr[f"tu_{i}"].data.eq(syn[i].o_u)]
            for name in ("tx", "ty", "tu"):
                m.d.comb += [wr[f"{name}_{i}"].addr.eq(syn[i].o_tag),
                             wr[f"{name}_{i}"].en.eq(syn[i].o_valid)]
            for r in range(2 * P):
                m.d.comb += [wr[f"y{r}_{i}"].addr.eq(syn[i].o_tag),
                             wr[f"y{r}_{i}"].data.eq(syn[i].o_y),
                             wr[f"y{r}_{i}"].en.eq(syn[i].o_valid)]

        # ---- CONTROL ------------------------------------------------------------------------
        shared = _Shared(ctrl=ctrl, idle=idle, rd=rd, wr=wr, maps=maps, map_wr=map_wr,
                         t_fixed=t_fixed, ti_bits=ti_bits, r_bits=r_bits, v_bits=v_bits,
                         epoch_bits=epoch_bits, bank=bank, f_d=f_d, f_sonar=f_sonar,
                         f_follow=f_follow, spk=spk, spk_out=spk_out, active=active,
                         active_now=active_now, hold=hold, n_live=n_live, t_live=t_live,
                         n_count=n_count, t_count=t_count, c_count=c_count, map2=map2, map3=map3,
                         cnt2=cnt2, cnt3=cnt3, l5_conn=l5_conn, complete=complete,
                         epoch_at=epoch_at, cut_at=cut_at, epoch_row=epoch_row, cut_row=cut_row,
                         ep_run=ep_run, ep_j=ep_j, ep_m=ep_m, ep_l=ep_l, ep_t=ep_t, ep_chg=ep_chg,
                         ep_l1=ep_l1, motor_latch=motor_latch, motor_win=motor_win,
                         motor_fired=motor_fired, clock=clock, rb_index=rb_index,
                         rb_region=rb_region)
        self._control(m, shared)

        # ---- readback (read ports while idle) and the INIT sweep ------------------------------
        self._readback(m, shared)
        with m.If(in_init):
            for name, mm in mems.items():
                init = [int(v) for v in mm.init] + [0] * (mm.depth - len(mm.init))
                value = (init[0] if len(set(init)) == 1 else
                         rom(m, init_addr, init, name=f"init_{name}", width=len(wr[name].data)))
                with m.If(init_addr < mm.depth):
                    m.d.comb += [wr[name].addr.eq(init_addr), wr[name].data.eq(value),
                                 wr[name].en.eq((1 << len(wr[name].en)) - 1)]
        return m

    def _control(self, m: Module, s: _Shared):
        fx, td = self._fixed, self._td
        ctrl, wr, rd = s.ctrl, s.wr, s.rd
        active, spk, spk_out = s.active_now, s.spk, s.spk_out
        hold = s.hold
        map2, map3, cnt2, cnt3 = s.map2, s.map3, s.cnt2, s.cnt3
        n_live, t_live, l5_conn, complete = s.n_live, s.t_live, s.l5_conn, s.complete
        epoch_at, cut_at, epoch_row, cut_row = (getattr(s, k) for k in (
            "epoch_at", "cut_at", "epoch_row", "cut_row"))
        ep_run, ep_j, ep_m, ep_t, ep_chg, ep_l1 = (getattr(s, k) for k in (
            "ep_run", "ep_j", "ep_m", "ep_t", "ep_chg", "ep_l1"))
        motor_latch, motor_win, motor_fired, clock = (getattr(s, k) for k in (
            "motor_latch", "motor_win", "motor_fired", "clock"))
        f_d, f_sonar, f_follow = s.f_d, s.f_sonar, s.f_follow
        r_bits, v_bits, epoch_bits = s.r_bits, s.v_bits, s.epoch_bits
        d_left, d_front, d_right = f_d

        # -- rewards (12), (13) of this tick's frame, for both kinds of movement
        regime = Signal(2, name="turn_regime")              # receptors.turn_regime + 1
        d_side = Mux(f_follow, d_right, d_left)
        d_min = Signal.like(d_front, name="turn_distance")
        m.d.comb += d_min.eq(Mux(d_front < d_side, d_front, d_side))
        m.d.comb += regime.eq(Mux(d_min < fx.turn_near_mm, 0, Mux(d_min > fx.turn_far_mm, 2, 1)))
        l1_now = [active[c] for c in T.L1_CLUSTERS]
        regime_now = regime                 # the regime a starting episode scores against
        if fx.regime_from_layer1:
            # learning.layer1_regime, + 1 as `regime`: front near (D) or follow side near -> 0,
            # side far -> 2, side at the target -> 1, no follow-side neuron active -> `regime`
            regime_now = Signal(2, name="turn_regime_layer1")
            l1_side = Mux(f_follow, l1_now[1 + 1], l1_now[1 + 0])
            near = Mux(f_follow, T.SIDE_NEURONS[1][0], T.SIDE_NEURONS[0][0])
            far = Mux(f_follow, T.SIDE_NEURONS[1][2], T.SIDE_NEURONS[0][2])
            with m.If(l1_now[0] == T.FRONT_NEURONS[0]):
                m.d.comb += regime_now.eq(0)
            with m.Elif(l1_side < 0):
                m.d.comb += regime_now.eq(regime)
            with m.Elif(l1_side == near):
                m.d.comb += regime_now.eq(0)
            with m.Elif(l1_side == far):
                m.d.comb += regime_now.eq(2)
            with m.Else():
                m.d.comb += regime_now.eq(1)
        reg = regime_now
        if fx.regime_from_start or fx.turn_from_start:
            # whether an episode runs at the start of the tick (ep_run does not change before
            # CTRL4)
            ran = Signal(name="hold_ran")
            with m.If(s.idle & self.tick):
                m.d.sync += ran.eq(ep_run)
        if fx.regime_from_start:
            # the regime latched at the episode's start while one runs, else this tick's
            reg = Signal(2, name="turn_regime_used")
            m.d.comb += reg.eq(Mux(ran, hold["regime"], regime_now))
        if fx.turn_from_start:
            # learning.value_from_start while an episode runs: TURN_KEPT + (13)'s value - its
            # value at the start, clamped to 0..TURN_VALUE_MAX; a starting one scores TURN_KEPT
            v_abs = rom(m, Cat(f_sonar, f_follow, reg), td.turn_value, name="turn_value", width=3)
            change = Signal(signed(5), name="turn_value_change")
            m.d.comb += change.eq(LP.TURN_KEPT + v_abs - hold["value"])
            v_used = Signal(3, name="turn_value_used")
            m.d.comb += v_used.eq(Mux(~ran, v_abs, Mux(change < 0, 0, Mux(
                change > TURN_VALUE_MAX, TURN_VALUE_MAX, change))))
            r_turn = rom(m, v_used, td.value_reward, name="reward_turn", width=r_bits)
            r_turn_start = Const(td.value_reward[LP.TURN_KEPT], r_bits)
        else:
            r_turn = rom(m, Cat(f_sonar, f_follow, reg), td.turn_reward, name="reward_turn",
                         width=r_bits)
            r_turn_start = r_turn
        r_fwd = Signal(r_bits, name="reward_forward")
        m.d.comb += r_fwd.eq(Mux(d_front >= fx.front_far_mm, TD_ONE,
                                 mulc_const(fx.forward_offset_mm + d_front, fx.k_per_mm,
                                            fx.s_per_mm)))

        def reward(mv):
            return Mux(mv == LP.FORWARD, r_fwd, r_turn)

        # -- CTRL0: winner-take-all gate, growth, TD operands ------------------------------------
        winner = [active[T.C_L4[side]] for side in range(2)]
        with m.If(ctrl[0]):
            gated = []
            for n in range(T.N_NEURONS):
                side = next((sd for sd in range(2)
                             if T.L4_BASE[sd] <= n < T.L4_BASE[sd] + T.N_L3), None)
                gated.append(spk[n] if side is None else spk[n] & (winner[side] == n))
            m.d.sync += spk_out.eq(Cat(*gated))

        # growth (selforg.grow): one n_in write queued per grown neuron, written in CTRL1-6.
        # The active neuron of a cluster is -1 or one of its members, so the offsets below are
        # in range whenever the growth condition holds.
        slots, grown, t_grown = [], [], []
        front, orient = active[T.C_FRONT], active[T.C_ORIENT]
        l1_sources = T.FRONT_NEURONS + T.SIDE_NEURONS[0] + T.SIDE_NEURONS[1]
        # a neuron's inputs are terminal slots: fixed terminals have fixed slots, a grown one the
        # slot it took (t_slot_of); the grown terminals take the next free slots, in queue order
        t_count, maps, map_wr = s.t_count, s.maps, s.map_wr
        fixed_slot = {k: i for i, k in enumerate(s.t_fixed)}
        t_next = t_count
        for side in range(2):
            q = [dict(valid=Signal(name=f"grow_s{side}_{lay}_valid"),
                      n=Signal(NEURON_BITS, name=f"grow_s{side}_{lay}_n"),
                      in0=Signal(TID, name=f"grow_s{side}_{lay}_in0"),
                      in1=Signal(TID, name=f"grow_s{side}_{lay}_in1"),
                      slot=Signal(NEURON_BITS, name=f"grow_s{side}_{lay}_slot"))
                 for lay in ("l2", "l3", "l4")]
            slots += q
            # layer 2: a front / side pair active together for the first time
            sd = active[T.C_LEFT + side]
            c2 = cnt2[side]
            n_side = len(T.SIDE_NEURONS[side])
            pair = Signal(range(len(T.FRONT_NEURONS) * n_side), name=f"grow_s{side}_pair")
            m.d.comb += pair.eq(_mul_const(front - T.FRONT_NEURONS[0], n_side)
                                + (sd - T.SIDE_NEURONS[side][0]))
            slot2 = _pick([map2[side * T.N_L2 + p] for p in range(T.N_L2)], pair)
            grow2 = Signal(name=f"grow_s{side}_l2")
            m.d.comb += grow2.eq((front >= 0) & (sd >= 0) & (slot2 < 0) & (c2 < T.N_L2))
            # the slots of the layer-2-class terminals of the L1 neurons (topology.l2_terminal_of)
            term_of = [fixed_slot[T.l2_terminal_of(n)] if n in l1_sources else 0
                       for n in range(T.N_L1)]
            # layer 3 (and its layer-4 neighbour): orientation + L2 neuron, first time
            l2 = active[T.C_L2[side]]
            c3 = cnt3[side]
            o_i = Signal(range(len(T.ORIENT_NEURONS)), name=f"grow_s{side}_orient")
            l2_i = Signal(range(T.N_L2), name=f"grow_s{side}_l2_index")
            m.d.comb += [o_i.eq(orient - T.ORIENT_NEURONS[0]), l2_i.eq(l2 - T.L2_BASE[side])]
            code = Signal(range(T.N_L3), name=f"grow_s{side}_code")
            m.d.comb += code.eq(_mul_const(o_i, T.N_L2) + l2_i)
            slot3 = _pick([map3[side * T.N_L3 + c] for c in range(T.N_L3)], code)
            grow3 = Signal(name=f"grow_s{side}_l3")
            m.d.comb += grow3.eq((orient >= 0) & (l2 >= 0) & (slot3 < 0) & (c3 < T.N_L3))
            grown += [grow2, grow3, grow3]
            # (t2_slot is t_next itself: a Signal copy of t_count would alias the register, and
            # the simulator's name for it would be the copy's)
            t2_slot = t_next
            t3_slot = Signal(TERM_BITS, name=f"grow_s{side}_t_l3_slot")
            m.d.comb += t3_slot.eq(t_next + grow2)
            t_next = t3_slot + grow3
            t_grown += [(grow2, T.T_L3_L2 + side * T.N_L2 + c2, t2_slot),
                        (grow3, T.T_L4 + side * T.N_L3 + c3, t3_slot)]
            orient_slot = rom(m, o_i, [fixed_slot[T.T_L3_ORIENT + o]
                                       for o in range(len(T.ORIENT_NEURONS))],
                              name=f"grow_s{side}_orient_slot", width=TERM_BITS)
            l2_port = maps["t_slot_of"].read_port(domain="comb")
            m.d.comb += l2_port.addr.eq(T.T_L3_L2 + side * T.N_L2 + l2_i)
            l2_slot = l2_port.data
            # the live bits of this side's layers (a bit written at a Value offset then decodes
            # only its layer's slice, not the whole vector)
            live2 = n_live[T.L2_BASE[side]:T.L2_BASE[side] + T.N_L2]
            live3 = n_live[T.L3_BASE[side]:T.L3_BASE[side] + T.N_L3]
            live4 = n_live[T.L4_BASE[side]:T.L4_BASE[side] + T.N_L3]
            t_base2, t_base3 = T.T_L3_L2 + side * T.N_L2, T.T_L4 + side * T.N_L3
            t_live2 = t_live[t_base2:t_base2 + T.N_L2]
            t_live3 = t_live[t_base3:t_base3 + T.N_L3]
            with m.If(ctrl[0]):
                m.d.sync += [q[0]["valid"].eq(grow2), q[1]["valid"].eq(grow3),
                             q[2]["valid"].eq(grow3)]
                with m.If(grow2):
                    m.d.sync += [slot2.eq(c2), c2.eq(c2 + 1),
                                 live2.bit_select(c2, 1).eq(1), t_live2.bit_select(c2, 1).eq(1),
                                 q[0]["n"].eq(T.L2_BASE[side] + c2),
                                 q[0]["in0"].eq(rom(m, front[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in0", width=TERM_BITS)),
                                 q[0]["in1"].eq(rom(m, sd[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in1", width=TERM_BITS))]
                with m.If(grow3):
                    m.d.sync += [slot3.eq(c3), c3.eq(c3 + 1),
                                 live3.bit_select(c3, 1).eq(1), live4.bit_select(c3, 1).eq(1),
                                 t_live3.bit_select(c3, 1).eq(1),
                                 q[1]["n"].eq(T.L3_BASE[side] + c3),
                                 q[1]["in0"].eq(orient_slot), q[1]["in1"].eq(l2_slot),
                                 q[2]["n"].eq(T.L4_BASE[side] + c3),
                                 q[2]["in0"].eq(t3_slot),
                                 q[2]["in1"].eq(fixed_slot[T.T_GATE + side])]
        # the grown neurons take the next free slots, in queue order
        P, lg = self._lanes, self._lanes.bit_length() - 1
        n_count = s.n_count
        nxt = n_count
        with m.If(ctrl[0]):
            for g, e in zip(grown, slots):
                m.d.sync += e["slot"].eq(nxt)
                nxt = nxt + g
            m.d.sync += n_count.eq(nxt)
        assert len(slots) <= schedule.CONTROL_CYCLES - 1
        for i, e in enumerate(slots):
            with m.If(ctrl[1 + i] & e["valid"]):
                for b in range(P):
                    with m.If(e["slot"][:lg] == b if lg else 1):
                        m.d.comb += [wr[f"nw_{b}"].addr.eq(e["slot"] >> lg),
                                     wr[f"nw_{b}"].data.eq(Cat(e["in0"], e["in1"], e["n"])),
                                     wr[f"nw_{b}"].en.eq(1)]
                m.d.comb += [map_wr["n_slot_of"].addr.eq(e["n"]),
                             map_wr["n_slot_of"].data.eq(e["slot"]), map_wr["n_slot_of"].en.eq(1)]
        tq = [dict(valid=Signal(name=f"grow_t{i}_valid"), k=Signal(TERM_BITS, name=f"grow_t{i}_k"),
                   slot=Signal(TERM_BITS, name=f"grow_t{i}_slot")) for i in range(len(t_grown))]
        with m.If(ctrl[0]):
            for (g, k, slot), e in zip(t_grown, tq):
                m.d.sync += [e["valid"].eq(g), e["k"].eq(k), e["slot"].eq(slot)]
            m.d.sync += t_count.eq(t_next)
        assert len(tq) <= schedule.CONTROL_CYCLES - 3     # CTRL5-6: connect_layer5
        # each new terminal's info word and slot-map entries: one write a cycle (tw_*), the
        # growth queue's in CTRL1-4, connect_layer5's in CTRL5-6
        tw_en = Signal(name="t_info_write")
        tw_slot = Signal(TERM_BITS, name="t_info_slot")
        tw_k = Signal(TERM_BITS, name="t_info_terminal")
        tw_info = rom(m, tw_k, [term_info(k) for k in range(T.N_TERMINALS)], name="t_info_rom",
                      width=s.ti_bits)
        for b in range(P):
            with m.If(tw_en & (tw_slot[:lg] == b if lg else 1)):
                m.d.comb += [wr[f"ti_{b}"].addr.eq(tw_slot >> lg), wr[f"ti_{b}"].data.eq(tw_info),
                             wr[f"ti_{b}"].en.eq(1)]
        m.d.comb += [map_wr["t_slot"].addr.eq(tw_slot), map_wr["t_slot"].data.eq(tw_k),
                     map_wr["t_slot"].en.eq(tw_en), map_wr["t_slot_of"].addr.eq(tw_k),
                     map_wr["t_slot_of"].data.eq(tw_slot), map_wr["t_slot_of"].en.eq(tw_en)]
        for i, e in enumerate(tq):
            with m.If(ctrl[1 + i] & e["valid"]):
                m.d.comb += [tw_en.eq(1), tw_slot.eq(e["slot"]), tw_k.eq(e["k"])]

        # TD operands (learning.step, first half)
        q_t = Signal(epoch_bits + 1, name="td_t")            # epoch[j, m] + 1
        q_tick = Signal.like(ep_t, name="td_tick")
        q_chg = Signal(name="td_changed")
        q_end = Signal(name="td_epoch_end")
        q_r = Signal(r_bits, name="td_r")
        end = ep_t + 1 == fx.epoch_ticks
        if fx.forward_stop_mm:
            # C.forward_stop: a learning forward whose dfront falls to the stop ends this tick
            q_stop = Signal(name="td_forward_stop")
            stop = ep_run & (ep_m == LP.FORWARD) & (d_front <= fx.forward_stop_mm)
            end = end | stop
            with m.If(ctrl[0]):
                m.d.sync += q_stop.eq(stop)
        changed = Cat(*[l1_now[i] != ep_l1[i] for i in range(N_L1_CLUSTERS)]).any()
        chg = ep_chg | changed
        if fx.winner_interrupt:          # the layer-4 winner of the episode's cluster changed
            chg = chg | (Mux(ep_j >= T.N_L3, winner[1], winner[0]) != T.L4_BASE[0] + ep_j)
        with m.If(ctrl[0]):
            m.d.sync += [q_t.eq(epoch_at[ep_j][ep_m] + 1), q_tick.eq(ep_t + 1),
                         q_chg.eq(chg), q_end.eq(ep_run & end), q_r.eq(reward(ep_m))]

        # -- CTRL1: V(St) (14) ------------------------------------------------------------------
        rp_w, vp_w = rd["r_prev"].data, rd["v_prev"].data
        q_v = Signal(signed(v_bits), name="td_v")
        q_vp = Signal(signed(v_bits), name="td_v_prev")
        q_ase = [Signal(ASE_BITS, name=f"td_ase_{T.L5_NAMES[k]}") for k in range(N_MOVES)]
        rp_m = Signal(r_bits, name="td_r_prev")
        m.d.comb += rp_m.eq(_pick(_fields(rp_w, r_bits, N_MOVES), ep_m))
        # the episode's three ASE words (items 3 ep_l + k), one read per step in CTRL0-2 (at
        # P < 3 they can share a bank), each captured a step later: q_ase[k] from CTRL k + 2
        ep_l = s.ep_l
        item0 = Signal(range(N_MOVES * T.N_L4), name="td_item")
        m.d.comb += item0.eq(_mul_const(ep_l, N_MOVES))
        a_bank_q = Signal(max(lg, 1), name="td_ase_bank_q")
        a_data = Array(rd[f"ase_{b}"].data for b in range(P))[a_bank_q]

        def ase_bank(item, b):
            return (item[:lg] == b) if lg else Const(1)
        for k in range(N_MOVES):
            item = item0 + k
            with m.If(ctrl[k]):
                for b in range(P):
                    with m.If(ase_bank(item, b)):
                        m.d.comb += rd[f"ase_{b}"].addr.eq(item >> lg)
                if lg:
                    m.d.sync += a_bank_q.eq(item[:lg])
            with m.If(ctrl[k + 1]):
                m.d.sync += q_ase[k].eq(a_data)
        with m.If(ctrl[1]):
            m.d.sync += q_vp.eq(_pick(_fields(vp_w, v_bits, N_MOVES), ep_m).as_signed())
            with m.Switch(q_t):
                for t, (c0, c1) in enumerate(np.asarray(fx.v_coef), start=1):
                    with m.Case(t):
                        m.d.sync += q_v.eq(_mul_const(q_r, int(c0)) + _mul_const(rp_m, int(c1)))

        # -- CTRL2: delta (10) ----------------------------------------------------------------
        q_delta = Signal(signed(signed_bits(*td.delta)), name="td_delta")
        with m.If(ctrl[2]):
            m.d.sync += q_delta.eq(q_r + _mulc(q_v, fx.k_gamma, fx.s_gamma) - q_vp)

        # -- CTRL3: ASE (11), saturating -------------------------------------------------------
        ase_m = Signal(ASE_BITS, name="td_ase_m")
        for k in range(N_MOVES):
            with m.If(ep_m == k):          # in CTRL3 the last word is still on the read port
                m.d.comb += ase_m.eq(q_ase[k] if k < N_MOVES - 1 else a_data)
        a_raw = Signal(signed(signed_bits(*td.ase_raw)), name="td_ase_raw")
        m.d.comb += a_raw.eq(ase_m + _mulc(q_delta, fx.k_eta, fx.s_eta))
        q_a = Signal(ASE_BITS, name="td_ase_new")
        with m.If(ctrl[3]):
            m.d.sync += q_a.eq(Mux(a_raw < 0, 0, Mux(a_raw > fx.ase_max, fx.ase_max, a_raw)))

        # -- CTRL4: commit the epoch (learning.step, _finish) ---------------------------------
        with m.If(ctrl[4] & ep_run):
            m.d.sync += [ep_t.eq(q_tick), ep_chg.eq(q_chg)]
            with m.If(q_end):
                m.d.comb += [wr["r_prev"].addr.eq(ep_j), wr["v_prev"].addr.eq(ep_j),
                             wr["r_prev"].data.eq(Cat(*[q_r] * N_MOVES)),
                             wr["v_prev"].data.eq(Cat(*[q_v] * N_MOVES))]
                for name in ("r_prev", "v_prev"):
                    m.d.comb += wr[name].en.eq(1 << ep_m)
                item_m = item0 + ep_m
                for b in range(P):
                    with m.If(ase_bank(item_m, b)):
                        m.d.comb += [wr[f"ase_{b}"].addr.eq(item_m >> lg),
                                     wr[f"ase_{b}"].data.eq(q_a), wr[f"ase_{b}"].en.eq(1)]
                # epoch[j, m] = t (epochs at a forward stop) and the finish of a movement
                q_e = q_t
                if fx.forward_stop_mm:
                    q_e = Mux(q_stop, fx.epochs, q_t)
                    with m.If(q_stop):
                        m.d.sync += motor_latch.eq(0)   # the latched forward does not go on
                e_new = [Mux(ep_m == k, q_e, epoch_at[ep_j][k]) for k in range(N_MOVES)]
                a_new = [Mux(ep_m == k, q_a, q_ase[k]) for k in range(N_MOVES)]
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
                        with m.If(q_a < fx.ase_init):                         # forward_cut
                            m.d.sync += cut_at[ep_j][LP.FORWARD].eq(1)
                    with m.Elif((e_new[LP.LEFT] == fx.epochs) & (e_new[LP.RIGHT] == fx.epochs)):
                        m.d.sync += [cut_at[ep_j][LP.LEFT].eq(which[0]),
                                     cut_at[ep_j][LP.RIGHT].eq(which[1])]
                with m.Elif(q_chg):
                    m.d.sync += ep_run.eq(0)            # interrupted
                with m.Else():
                    m.d.sync += [ep_t.eq(0), ep_chg.eq(0)] + [
                        ep_l1[i].eq(l1_now[i]) for i in range(N_L1_CLUSTERS)]

        # -- CTRL0-3: the variants' state H (learning._track_winners, at the start of step) ----
        if hold:
            with m.If(ctrl[0]):
                for side in range(2):
                    m.d.sync += hold["winner"][side].eq(winner[side])
                    if fx.start_hold_ticks:         # how long the winner has held, saturating
                        h_t = hold["ticks"][side]
                        with m.If(winner[side] != hold["winner"][side]):
                            m.d.sync += h_t.eq(0)
                        with m.Elif(h_t < fx.start_hold_ticks):
                            m.d.sync += h_t.eq(h_t + 1)
        if fx.relearn_ticks:
            # relearning: relearn_ticks out of the target distance (regime not 0) with no episode
            # running; the completed follow-side winner j is then learned again: in CTRL0 its
            # complete bit, epoch and cut rows, in CTRL1-3 one of its ASE items each (3 l + m,
            # connection slot l; at P < 3 two may share a bank) back to ase_init
            h_out = hold["out"]
            w = Mux(f_follow, winner[1], winner[0])
            r_j = Signal(J_BITS, name="relearn_j")
            m.d.comb += r_j.eq(w - T.L4_BASE[0])
            fire = Signal(name="relearn")
            m.d.comb += fire.eq((regime != 1) & ~ep_run & (h_out >= fx.relearn_ticks - 1)
                                & (w >= 0) & complete.bit_select(r_j, 1))
            r_q = Signal(name="relearn_q")
            r_item = Signal(range(N_MOVES * T.N_L4), name="relearn_item")
            r_l = s.maps["connection_slot_of"].read_port(domain="comb")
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
                                 r_item.eq(_mul_const(r_l.data, N_MOVES))]
            for k in range(N_MOVES):
                item = r_item + k
                with m.If(ctrl[1 + k] & r_q):
                    for b in range(P):
                        with m.If(ase_bank(item, b)):
                            m.d.comb += [wr[f"ase_{b}"].addr.eq(item >> lg),
                                         wr[f"ase_{b}"].data.eq(fx.ase_init),
                                         wr[f"ase_{b}"].en.eq(1)]

        # -- CTRL5: start (or resume) a learning movement -------------------------------------
        perms = [LP.PERMUTATIONS[o] for o in self._orders]
        cand = []
        for side in range(2):
            n = winner[side]
            j = Signal(J_BITS, name=f"start_j_{side}")
            m.d.comb += j.eq(n - T.L4_BASE[0])
            ok = Signal(name=f"start_ok_{side}")
            start = ((n >= 0) & spk.bit_select(n[:NEURON_BITS], 1)
                     & l5_conn.bit_select(j, 1) & ~complete.bit_select(j, 1))
            if fx.start_hold_ticks:       # the winner has held start_hold_ticks
                start = start & (hold["ticks"][side] >= fx.start_hold_ticks)
            m.d.comb += ok.eq(start)
            cand.append((ok, j))
        s_ok = Signal(name="start_ok")
        s_j = Signal(J_BITS, name="start_j")
        m.d.comb += [s_ok.eq(cand[0][0] | cand[1][0]),
                     s_j.eq(Mux(cand[0][0], cand[0][1], cand[1][1]))]
        s_m = Signal(M_BITS, name="start_m")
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
        l_port = s.maps["connection_slot_of"].read_port(domain="comb")
        m.d.comb += l_port.addr.eq(s_j)
        with m.If(ctrl[5] & ~ep_run & s_ok):
            with m.If(epoch_at[s_j][s_m] == 0):                       # td.start
                m.d.comb += [wr["r_prev"].addr.eq(s_j), wr["v_prev"].addr.eq(s_j),
                             wr["r_prev"].data.eq(Cat(*[Mux(s_m == LP.FORWARD, r_fwd,
                                                             r_turn_start)] * N_MOVES)),
                             wr["v_prev"].data.eq(Cat(*[Const(fx.v0, signed(v_bits))] * N_MOVES)),
                             wr["r_prev"].en.eq(1 << s_m), wr["v_prev"].en.eq(1 << s_m)]
            m.d.sync += [ep_run.eq(1), ep_j.eq(s_j), ep_m.eq(s_m), ep_t.eq(0), ep_chg.eq(0),
                         ep_l.eq(l_port.data),
                         motor_latch.eq(1 << s_m), motor_win.eq(0)]
            m.d.sync += [ep_l1[i].eq(l1_now[i]) for i in range(N_L1_CLUSTERS)]
            if hold:
                m.d.sync += hold["regime"].eq(regime_now)
            if fx.turn_from_start:
                m.d.sync += hold["value"].eq(v_abs)

        # -- CTRL6: motor latch (motor.step), connect_layer5, tick counter --------------------
        fired = spk[T.L5_BASE:T.L5_BASE + N_MOVES]
        w1 = Signal.like(motor_win, name="motor_win_1")
        f1 = Signal.like(motor_fired, name="motor_fired_1")
        m.d.comb += [w1.eq(motor_win), f1.eq(motor_fired)]
        with m.If(motor_win == 0):
            with m.If(fired != 0):
                m.d.comb += [w1.eq(fx.motor_window), f1.eq(fired)]
        with m.Else():
            m.d.comb += f1.eq(motor_fired | fired)
        w2 = Signal.like(motor_win, name="motor_win_2")
        l2_ = Signal.like(motor_latch, name="motor_latch_2")
        m.d.comb += [w2.eq(w1), l2_.eq(motor_latch)]
        with m.If(w1 > 0):
            m.d.comb += w2.eq(w1 - 1)
            with m.If(w1 == 1):
                m.d.comb += l2_.eq(f1)
        conn = []
        for side in range(2):
            n = winner[side]
            j = Signal(J_BITS, name=f"connect_j_{side}")
            m.d.comb += j.eq(n - T.L4_BASE[0])
            ok = Signal(name=f"connect_ok_{side}")
            m.d.comb += ok.eq((n >= 0) & spk_out.bit_select(n[:NEURON_BITS], 1)
                              & ~l5_conn.bit_select(j, 1))
            conn.append((ok, j))
        # connect_layer5: the new connections (both sides at once) take the next connection and
        # terminal slots (their ASE words hold ase_init since the INIT sweep). Their slot-map
        # entries are written one connection a cycle (cw): side 0's in CTRL5, side 1's in CTRL6
        # (what decides them, the winners, spk_out, l5_conn and the counts, is the same in
        # both: only CTRL0 and CTRL6 change it), the registers in CTRL6
        c_count = s.c_count
        cw = dict(en=Signal(name="connect_write"), j=Signal(J_BITS, name="connect_write_j"),
                  l=Signal(J_BITS, name="connect_write_slot"),
                  t=Signal(TERM_BITS, name="connect_write_terminal_slot"))
        t_nxt, c_nxt = t_count, c_count
        for side, (ok, j) in enumerate(conn):
            with m.If(ctrl[5 + side]):
                m.d.comb += [cw["en"].eq(ok), cw["j"].eq(j), cw["l"].eq(c_nxt), cw["t"].eq(t_nxt)]
            t_nxt, c_nxt = t_nxt + ok, c_nxt + ok
        with m.If(cw["en"]):
            m.d.comb += [tw_en.eq(1), tw_slot.eq(cw["t"]), tw_k.eq(T.T_L5 + cw["j"])]
        for name, addr, value in (("c_slot", cw["l"], cw["j"]),
                                  ("c_terminal_slot", cw["l"], cw["t"]),
                                  ("connection_slot_of", cw["j"], cw["l"])):
            m.d.comb += [map_wr[name].addr.eq(addr), map_wr[name].data.eq(value),
                         map_wr[name].en.eq(cw["en"])]
        with m.If(ctrl[6]):
            m.d.sync += [motor_win.eq(w2), motor_fired.eq(f1), motor_latch.eq(l2_),
                         self.motor.eq(Mux(ep_run, 1 << ep_m, l2_)), clock.eq(clock + 1)]
            for ok, j in conn:
                with m.If(ok):
                    m.d.sync += [l5_conn.bit_select(j, 1).eq(1),
                                 t_live[T.T_L5:T.T_L5 + T.N_L4].bit_select(j, 1).eq(1),
                                 epoch_row[j].eq(0), cut_row[j].eq(0)]
            m.d.sync += [t_count.eq(t_nxt), c_count.eq(c_nxt)]

    def _readback(self, m: Module, s: _Shared):
        """``rb_data`` two cycles after ``rb_addr``: cycle 1 the registered address selects a
        register (into ``rb_register_q``) or addresses the memories (the terminal and neuron
        regions through the slot maps), cycle 2 the memory data or the register."""
        rb_index, rb_region = s.rb_index, s.rb_region
        rd, idle, ctrl = s.rd, s.idle, s.ctrl
        P, lg = self._lanes, self._lanes.bit_length() - 1
        w = self._rb_width
        tb = self._tables
        region_q = Signal(REGION_BITS, name="rb_region_q")
        index_q = Signal(INDEX_BITS, name="rb_index_q")
        reg_q = Signal(w, name="rb_register_q")
        mem_q = Signal(name="rb_from_memory_q")
        m.d.sync += [region_q.eq(rb_region), index_q.eq(rb_index)]
        j = rb_index >> 2
        mv = rb_index[:2]

        # slots of the addressed terminal / neuron
        k = rb_index[:TERM_BITS]
        n = Signal(NEURON_BITS, name="rb_neuron")
        m.d.comb += n.eq(Mux(rb_region == REGION["n_in"].number, rb_index >> 1, rb_index))
        ts_port = s.maps["t_slot_of"].read_port(domain="comb")
        ns_port = s.maps["n_slot_of"].read_port(domain="comb")
        ts = Signal(TERM_BITS, name="rb_t_slot")
        ns = Signal(NEURON_BITS, name="rb_n_slot")
        m.d.comb += [ts_port.addr.eq(k), ns_port.addr.eq(n), ts.eq(ts_port.data),
                     ns.eq(ns_port.data)]
        t_bank_q = Signal(max(lg, 1), name="rb_t_bank_q")
        n_bank_q = Signal(max(lg, 1), name="rb_n_bank_q")
        m.d.sync += [t_bank_q.eq(ts[:lg] if lg else 0), n_bank_q.eq(ns[:lg] if lg else 0)]
        # the ASE word of (j, m): item 3 l + m of j's connection slot l
        l_port = s.maps["connection_slot_of"].read_port(domain="comb")
        m.d.comb += l_port.addr.eq(j[:J_BITS])
        a_item = Signal(range(4 * T.N_L4), name="rb_ase_item")
        m.d.comb += a_item.eq(_mul_const(l_port.data, N_MOVES) + mv)
        a_bank_q = Signal(max(lg, 1), name="rb_ase_bank_q")
        m.d.sync += a_bank_q.eq(a_item[:lg] if lg else 0)
        with m.If(idle):
            for b in range(P):
                m.d.comb += rd[f"ase_{b}"].addr.eq(a_item >> lg)
                m.d.comb += [rd[f"{name}_{b}"].addr.eq(ts >> lg) for name in ("tx", "ty", "tu")]
                m.d.comb += [rd[f"{name}_{b}"].addr.eq(ns >> lg)
                             for name in ("nv", "nref", "act", "nw")]
        for name in ("r_prev", "v_prev"):
            m.d.comb += rd[name].addr.eq(Mux(ctrl.any(), s.ep_j, rb_index >> 2))
        t_live_k = s.t_live.bit_select(k, 1)
        n_mem = s.n_live.bit_select(n, 1)

        reg_sources = {
            "rec_phase": _pick([s.bank.phase[i] for i in range(len(T.RECEPTORS))], rb_index),
            "tx": Const(ONE, X_BITS), "tu": Const(0, U_BITS),
            "ty": Const(0, Y_BITS),
            "t_live": t_live_k,
            "t_src": rom(m, rb_index, [int(v) & 0xFF for v in tb["t_src"]], name="rb_t_src",
                         width=TID.width).as_signed(),
            "t_cls": rom(m, rb_index, [int(v) for v in tb["t_cls"]], name="rb_t_cls"),
            "nv": Const(0), "nref": Const(0), "act": Const(0),
            "n_in": Const(-1, TID),
            "n_live": s.n_live.bit_select(rb_index, 1),
            "n_cls": rom(m, rb_index, [int(v) for v in tb["n_cls"]], name="rb_n_cls"),
            "spk_out": s.spk_out.bit_select(rb_index, 1),
            "active": _pick([s.active[i] for i in range(T.N_CLUSTERS)], rb_index),
            "map2": _pick([s.map2[i] for i in range(2 * T.N_L2)], rb_index),
            "cnt2": _pick([s.cnt2[i] for i in range(2)], rb_index),
            "map3": _pick([s.map3[i] for i in range(2 * T.N_L3)], rb_index),
            "cnt3": _pick([s.cnt3[i] for i in range(2)], rb_index),
            "l5_conn": s.l5_conn.bit_select(rb_index, 1),
            "complete": s.complete.bit_select(rb_index, 1),
            "order": rom(m, rb_index, list(self._orders), name="rb_order"),
            "ase": Const(0, ASE_BITS),
            "epoch": s.epoch_at[j][mv], "cut": s.cut_at[j][mv],
            "clock": s.clock,
        }
        from_mem = {"tx": t_live_k, "ty": t_live_k, "tu": t_live_k,
                    "ase": s.l5_conn.bit_select(j, 1) & (mv < N_MOVES),
                    "nv": n_mem, "nref": n_mem, "act": n_mem, "n_in": n_mem,
                    "r_prev": 1, "v_prev": 1}
        ep_vals = [s.ep_run, s.ep_j, s.ep_m, s.ep_t, s.ep_chg] + [
            s.ep_l1[i] for i in range(N_L1_CLUSTERS)]
        motor_vals = [s.motor_latch, s.motor_win, s.motor_fired]
        m.d.sync += mem_q.eq(0)
        with m.Switch(rb_region):
            for name in list(reg_sources) + [k for k in from_mem if k not in reg_sources]:
                with m.Case(REGION[name].number):
                    if name in reg_sources:
                        m.d.sync += reg_q.eq(reg_sources[name])
                    if name in from_mem:
                        m.d.sync += mem_q.eq(from_mem[name])
            with m.Case(REGION["ep"].number):
                with m.Switch(rb_index):
                    for i, v in enumerate(ep_vals):
                        with m.Case(i):
                            m.d.sync += reg_q.eq(v)
            with m.Case(REGION["motor"].number):
                with m.Switch(rb_index):
                    for i, v in enumerate(motor_vals):
                        with m.Case(i):
                            m.d.sync += reg_q.eq(v)
            hold = s.hold
            if hold:
                regime = Signal(signed(3), name="rb_hold_regime")     # turn_regime: -1, 0, 1
                m.d.comb += regime.eq(hold["regime"] - 1)
                hold_vals = [hold["winner"][0], hold["winner"][1]] + [
                    hold["ticks"][i] if "ticks" in hold else 0 for i in range(2)] + [
                    regime, hold.get("out", 0), hold.get("value", 0)]
                with m.Case(REGION["hold"].number):
                    with m.Switch(rb_index):
                        for i, v in enumerate(hold_vals):
                            with m.Case(i):
                                m.d.sync += reg_q.eq(v)

        def banked(name, bank_q):
            return Array(rd[f"{name}_{b}"].data for b in range(P))[bank_q]
        nw = banked("nw", n_bank_q)
        in_slot = nw.word_select(index_q[0], TID.width).as_signed()     # a terminal slot or -1
        in_port = s.maps["t_slot"].read_port(domain="comb")
        m.d.comb += in_port.addr.eq(in_slot[:TERM_BITS])
        mem_sources = {
            "tx": banked("tx", t_bank_q), "ty": banked("ty", t_bank_q),
            "tu": banked("tu", t_bank_q), "ase": banked("ase", a_bank_q),
            "nv": banked("nv", n_bank_q), "nref": banked("nref", n_bank_q),
            "act": banked("act", n_bank_q),
            "n_in": Mux(in_slot < 0, Const(-1, TID), in_port.data),
            "r_prev": _pick(_fields(rd["r_prev"].data, self._td.r_bits, N_MOVES), index_q[:2]),
            "v_prev": _pick(_fields(rd["v_prev"].data, self._td.v_bits, N_MOVES),
                            index_q[:2]).as_signed(),
        }
        m.d.comb += self.rb_data.eq(reg_q)
        with m.If(mem_q):
            with m.Switch(region_q):
                for name, src in mem_sources.items():
                    with m.Case(REGION[name].number):
                        m.d.comb += self.rb_data.eq(src)


@dataclass
class _Shared:
    """What `Controller._core` hands to its control steps (`Controller._control`) and readback
    (`Controller._readback`): the sequencing signals, the memory ports, the frame and the state
    registers."""
    ctrl: object
    idle: object
    rd: object
    wr: object
    maps: object
    map_wr: object
    t_fixed: object
    ti_bits: object
    r_bits: object
    v_bits: object
    epoch_bits: object
    bank: object
    f_d: object
    f_sonar: object
    f_follow: object
    spk: object
    spk_out: object
    active: object
    active_now: object
    hold: object
    n_live: object
    t_live: object
    n_count: object
    t_count: object
    c_count: object
    map2: object
    map3: object
    cnt2: object
    cnt3: object
    l5_conn: object
    complete: object
    epoch_at: object
    cut_at: object
    epoch_row: object
    cut_row: object
    ep_run: object
    ep_j: object
    ep_m: object
    ep_l: object
    ep_t: object
    ep_chg: object
    ep_l1: object
    motor_latch: object
    motor_win: object
    motor_fired: object
    clock: object
    rb_index: object
    rb_region: object
