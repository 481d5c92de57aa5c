"""The whole controller in one lane (P = 1), bit-exact `model.kernel` tick by tick.

`Controller(fixed=, seed=)` holds every state variable of `model.controller.State` (except the
ASE log) and runs one kernel tick per ``tick`` request as a sequence of pipelined passes over
the live part of the network (`hdl.schedule` gives the cycle count):

    IDLE     frame latched (distances clamped to d_max_mm), ReceptorBank advanced
    L5       for each L4 neuron connected to layer 5 and each movement m: y of its layer-5
             terminal x ASE (Layer5Input), summed into I_m if the connection transmits (the
             transmit mask from the episode state at the start of the tick)
    NEURON   for each live neuron in index order: n_in -> two y reads -> input current (own class
             y << 4, GateInput, or I_m) -> MembraneUnit -> v, refractory, trace written back; the
             raw spike into ``spk``; a running per-cluster argmax of the new traces -> ``active``
    TERMINAL for each live terminal: x, y, U and last tick's gated spike -> SynapseUnit -> back
    CTRL0-7  layer-4 winner-take-all (``spk_out``), growth of layers 2-4, the TD protocol (epoch
             count, interruption, V, delta, ASE, cut rules, movement start), connect_layer5,
             the motor latch; ``done`` strobes in the cycle after CTRL7

All y reads of the L5 and NEURON passes happen before the TERMINAL pass writes y, and the
TERMINAL pass reads ``spk_out`` before CTRL0 overwrites it: the kernel's "state at the start of
the tick" by construction. Live items are found with a find-first-set over the live masks
(``n_live``, ``t_live``, ``l5_conn``), one per cycle. After reset an INIT sweep rewrites every
memory word with its initial value (``busy`` high).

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
from model.blocks.receptors import turn_value
from model.blocks.selforg import movement_orders
from model.controller import _golden_constants
from model.fixed import ASE_BITS, MEM_BITS, ONE, TD_ONE, FixedParams, mulc
from model.frame import N_SONARS

from . import schedule
from .consts import bits_for, check_fixed, class_column, mulc_const, rom
from .neuron import GateInput, Layer5Input, MembraneUnit, input_bound, input_from_y
from .receptors import ReceptorBank
from .synapse import U_BITS, X_BITS, Y_BITS, SynapseUnit

__all__ = ["Controller", "Region", "REGIONS", "REGION", "RB_LATENCY", "td_ranges", "signed_bits"]

N_MOVES = len(T.L5_NAMES)                       # forward, left, right
NEURON_BITS = bits_for(T.N_NEURONS - 1)
TERM_BITS = bits_for(T.N_TERMINALS - 1)
NID = signed(NEURON_BITS + 1)                   # a neuron index or -1 (none)
TID = signed(TERM_BITS + 1)                     # a terminal index or -1
J_BITS = bits_for(T.N_L4 - 1)
M_BITS = bits_for(N_MOVES - 1)
NO_CLUSTER = T.N_CLUSTERS                       # cluster ROM value of the layer-5 neurons
CLUSTER_BITS = bits_for(NO_CLUSTER)
N_L1_CLUSTERS = len(T.L1_CLUSTERS)
SONAR_BITS = bits_for(N_SONARS - 1)
EP_FIELDS = ("running", "l4", "movement", "tick", "changed") + tuple(
    f"l1_{T.CLUSTERS[c][0]}" for c in T.L1_CLUSTERS)      # model.blocks.learning: S.ep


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

    @property
    def r_bits(self) -> int:
        return bits_for(self.reward[1])

    @property
    def v_bits(self) -> int:
        return signed_bits(*self.v_prev)


def td_ranges(fixed: FixedParams) -> TdRanges:
    """Evaluate the golden reward over every input and propagate intervals through (10), (11),
    (14): the widths of r, V, delta and the unclamped ASE follow."""
    C = _golden_constants(fixed)
    frame = np.zeros(5, np.int64)
    fwd = []
    for d in range(fixed.d_max_mm + 1):
        frame[1] = d
        fwd.append(int(golden.td.reward(LP.FORWARD, frame, 0, C)))
    turn = []
    for regime in (-1, 0, 1, 2):
        for follow in (0, 1):
            for sonar in range(1 << SONAR_BITS):
                if regime > 1 or sonar >= N_SONARS:
                    turn.append(0)       # unused codes
                    continue
                value = int(turn_value(sonar, follow, regime, C.turn_ideal_offset))
                turn.append(int(golden.td.reward(LP.LEFT, frame, value, C)))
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
                    turn_reward=tuple(turn))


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
    ]
    return tuple(Region(name, i, depth, sg, stride, cols)
                 for i, (name, depth, sg, stride, cols) in enumerate(spec))


REGIONS = _regions()
REGION = {r.name: r for r in REGIONS}
INDEX_BITS = bits_for(max(r.depth for r in REGIONS) - 1)
REGION_BITS = bits_for(len(REGIONS) - 1)
RB_LATENCY = 2


def _ffs(m: Module, mask: Signal, name: str):
    """Lowest set bit of mask: (index, mask with that bit cleared), combinational."""
    w = len(mask)
    low = Signal(w, name=f"{name}_low")
    m.d.comb += low.eq(mask & (~mask + 1))                 # isolate the lowest one
    idx = Signal(bits_for(w - 1), name=f"{name}_idx")
    for b in range(len(idx)):
        bits = [low[i] for i in range(w) if (i >> b) & 1]
        m.d.comb += idx[b].eq(Cat(*bits).any() if bits else 0)
    rest = Signal(w, name=f"{name}_rest")
    m.d.comb += rest.eq(mask & ~low)
    return idx, rest


def _pick(items, index):
    """items[index] for a Value index, as a multiplexer. (A variable ``word_select`` with a
    stride that is not a power of two is a multiplication by the stride, which synthesis maps to
    a DSP block.)"""
    return Array(items)[index]


def _lanes(word, width: int, n: int) -> list:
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
    motor latch, one kernel tick (`model.kernel`) per ``tick`` request, bit-exact.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`.
    seed : int
        The controller seed: the movement orders are `movement_orders(seed, 36)` (a ROM), as in
        `model.controller.GoldenController(seed=seed)`.
    clock_bits : int
        Width of the tick counter (``clock``), which wraps.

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

    def __init__(self, *, fixed: FixedParams, seed: int = 0, clock_bits: int = 32):
        check_fixed(fixed)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        if isinstance(clock_bits, bool) or not isinstance(clock_bits, int) or clock_bits < 1:
            raise ValueError(f"clock_bits must be a positive integer, not {clock_bits!r}")
        self._fixed = fixed
        self._seed = seed
        self._clock_bits = clock_bits
        self._td = td_ranges(fixed)
        self._orders = tuple(movement_orders(seed, T.N_L4))
        self._tables = T.static_tables()
        # the streaming argmax needs every cluster to be one ascending run of neuron indices
        bases = [b for _, b, _ in T.CLUSTERS]
        assert bases == sorted(bases) and all(
            T.CLUSTERS[i][1] + T.CLUSTERS[i][2] <= T.CLUSTERS[i + 1][1]
            for i in range(len(T.CLUSTERS) - 1))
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
        m.submodules.synapse = syn = SynapseUnit(fixed=fx, tag_width=TERM_BITS)
        m.submodules.membrane = mem = MembraneUnit(fixed=fx, current_width=cur_bits,
                                                   tag_width=NEURON_BITS + act_bits)
        m.submodules.gate = gate = GateInput(fixed=fx)
        m.submodules.l5in = l5in = Layer5Input(fixed=fx)

        # ---- memories -------------------------------------------------------------------------
        n_in_init = [(int(a) & 0xFF) | ((int(b) & 0xFF) << 8) for a, b in tb["n_in"]]
        mems = dict(
            tx=Memory(shape=X_BITS, depth=T.N_TERMINALS, init=[ONE] * T.N_TERMINALS),
            ty=Memory(shape=Y_BITS, depth=T.N_TERMINALS, init=[]),
            tu=Memory(shape=U_BITS, depth=T.N_TERMINALS, init=[]),
            nv=Memory(shape=MEM_BITS, depth=T.N_NEURONS, init=[]),
            nref=Memory(shape=ref_bits, depth=T.N_NEURONS, init=[]),
            act=Memory(shape=act_bits, depth=T.N_NEURONS, init=[]),
            n_in=Memory(shape=2 * TID.width, depth=T.N_NEURONS, init=n_in_init),
            ase=Memory(shape=N_MOVES * ASE_BITS, depth=T.N_L4, init=[]),
            r_prev=Memory(shape=N_MOVES * r_bits, depth=T.N_L4, init=[]),
            v_prev=Memory(shape=N_MOVES * v_bits, depth=T.N_L4, init=[]),
        )
        for name, mm in mems.items():
            m.submodules[name] = mm
        rd = {name: mm.read_port() for name, mm in mems.items()}
        rd["ty_b"] = mems["ty"].read_port()
        wr = {name: mems[name].write_port() for name in ("tx", "ty", "tu", "nv", "nref", "act",
                                                          "n_in")}
        for name, g in (("ase", ASE_BITS), ("r_prev", r_bits), ("v_prev", v_bits)):
            wr[name] = mems[name].write_port(granularity=g)

        # ---- registers (the golden state arrays not in memories) ------------------------------
        n_live0 = np.zeros(T.N_NEURONS, np.int64)
        n_live0[:T.L2_BASE[0]] = 1
        n_live0[T.L5_BASE:] = 1
        t_live0 = np.zeros(T.N_TERMINALS, np.int64)
        t_live0[:T.T_L3_L2] = 1
        t_live0[T.T_GATE:T.T_GATE + 2] = 1
        spk = Signal(T.N_NEURONS, name="spk")               # this tick's raw spikes
        spk_out = Signal(T.N_NEURONS, name="spk_out")       # gated spikes (terminals' input)
        n_live = Signal(T.N_NEURONS, name="n_live", init=_bits(n_live0))
        t_live = Signal(T.N_TERMINALS, name="t_live", init=_bits(t_live0))
        active = Signal(data.ArrayLayout(NID, T.N_CLUSTERS), name="active",
                        init=[-1] * T.N_CLUSTERS)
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

        # ---- sequencing ------------------------------------------------------------------------
        drain = Signal(range(max(schedule.L5_DRAIN, schedule.NEURON_DRAIN,
                                 schedule.TERMINAL_DRAIN) + 1), name="drain")
        init_addr = Signal(range(schedule.INIT_CYCLES + 1), name="init_addr")
        pend_l5 = Signal(T.N_L4, name="pend_l5")
        l5_m = Signal(M_BITS, name="l5_m")
        pend_n = Signal(T.N_NEURONS, name="pend_n")
        pend_t = Signal(T.N_TERMINALS, name="pend_t")
        l5_issue = Signal(name="l5_issue")
        n_issue = Signal(name="n_issue")
        t_issue = Signal(name="t_issue")
        in_init = Signal(name="in_init")
        idle = Signal(name="idle")
        ctrl = Signal(schedule.CONTROL_CYCLES, name="ctrl")   # one-hot control step
        j_l5, rest_l5 = _ffs(m, pend_l5, "pend_l5")
        n0, rest_n = _ffs(m, pend_n, "pend_n")
        k0, rest_t = _ffs(m, pend_t, "pend_t")

        start_neurons = [spk.eq(0), active.as_value().eq((1 << len(active.as_value())) - 1)]
        cur_c = Signal(CLUSTER_BITS, name="argmax_cluster", init=NO_CLUSTER)
        best_a = Signal(act_bits, name="argmax_trace")
        best_n = Signal(NID, name="argmax_neuron")

        m.d.comb += self.busy.eq(~idle)
        m.d.sync += self.done.eq(0)
        with m.If(self.tick & ~idle):
            m.d.sync += self.overrun.eq(1)

        with m.FSM(init="INIT"):
            with m.State("INIT"):
                m.d.comb += in_init.eq(1)
                m.d.sync += init_addr.eq(init_addr + 1)
                with m.If(init_addr == schedule.INIT_CYCLES - 1):
                    m.next = "IDLE"
            with m.State("IDLE"):
                m.d.comb += idle.eq(1)
                with m.If(self.tick):
                    for reg, port in zip(f_d, (self.d_left, self.d_front, self.d_right)):
                        m.d.sync += reg.eq(Mux(port > fx.d_max_mm, fx.d_max_mm, port))
                    m.d.sync += [f_sonar.eq(self.closest_sonar), f_follow.eq(self.follow),
                                 pend_l5.eq(l5_conn), l5_m.eq(0)] + [a.eq(0) for a in acc]
                    with m.If(l5_conn.any()):
                        m.next = "L5"
                    with m.Else():
                        m.d.sync += drain.eq(schedule.L5_DRAIN - 1)
                        m.next = "L5_DRAIN"
            with m.State("L5"):
                m.d.comb += l5_issue.eq(1)
                with m.If(l5_m == N_MOVES - 1):
                    m.d.sync += [l5_m.eq(0), pend_l5.eq(rest_l5)]
                    with m.If(rest_l5 == 0):
                        m.d.sync += drain.eq(schedule.L5_DRAIN - 1)
                        m.next = "L5_DRAIN"
                with m.Else():
                    m.d.sync += l5_m.eq(l5_m + 1)
            with m.State("L5_DRAIN"):
                m.d.sync += drain.eq(drain - 1)
                with m.If(drain == 0):
                    m.d.sync += [pend_n.eq(n_live), cur_c.eq(NO_CLUSTER)] + start_neurons
                    m.next = "NEURON"
            with m.State("NEURON"):
                m.d.comb += n_issue.eq(1)
                m.d.sync += pend_n.eq(rest_n)
                with m.If(rest_n == 0):
                    m.d.sync += drain.eq(schedule.NEURON_DRAIN - 1)
                    m.next = "NEURON_DRAIN"
            with m.State("NEURON_DRAIN"):
                m.d.sync += drain.eq(drain - 1)
                with m.If(drain == 0):
                    m.d.sync += pend_t.eq(t_live)
                    m.next = "TERMINAL"
            with m.State("TERMINAL"):
                m.d.comb += t_issue.eq(1)
                m.d.sync += pend_t.eq(rest_t)
                with m.If(rest_t == 0):
                    m.d.sync += drain.eq(schedule.TERMINAL_DRAIN - 1)
                    m.next = "TERMINAL_DRAIN"
            with m.State("TERMINAL_DRAIN"):
                m.d.sync += drain.eq(drain - 1)
                with m.If(drain == 0):
                    m.next = "CTRL0"
            for i in range(schedule.CONTROL_CYCLES):
                with m.State(f"CTRL{i}"):
                    m.d.comb += ctrl[i].eq(1)
                    if i + 1 < schedule.CONTROL_CYCLES:
                        m.next = f"CTRL{i + 1}"
                    else:
                        m.d.sync += self.done.eq(1)
                        m.next = "IDLE"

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

        # ---- L5 pass: layer-5 input currents ---------------------------------------------------
        # transmit mask from the start-of-tick state (learning.transmit_mask)
        tmask0 = Signal(name="l5_transmit")
        m.d.comb += tmask0.eq(l5_conn.bit_select(j_l5, 1) & ~cut_at[j_l5][l5_m]
                              & (complete.bit_select(j_l5, 1)
                                 | (ep_run & (ep_j == j_l5) & (ep_m == l5_m))))
        l5_s = [dict(valid=Signal(name=f"l5_s{i}_valid"), m=Signal(M_BITS, name=f"l5_s{i}_m"),
                     mask=Signal(name=f"l5_s{i}_mask")) for i in range(1 + Layer5Input.LATENCY)]
        m.d.sync += [l5_s[0]["valid"].eq(l5_issue), l5_s[0]["m"].eq(l5_m),
                     l5_s[0]["mask"].eq(tmask0)]
        for a, b in zip(l5_s, l5_s[1:]):
            m.d.sync += [b[k].eq(a[k]) for k in a]
        m.d.comb += [l5in.i_valid.eq(l5_s[0]["valid"]), l5in.i_y.eq(rd["ty"].data),
                     l5in.i_ase.eq(_pick(_lanes(rd["ase"].data, ASE_BITS, N_MOVES),
                                         l5_s[0]["m"]))]
        last = l5_s[Layer5Input.LATENCY]
        with m.If(l5in.o_valid & last["mask"]):
            for k in range(N_MOVES):
                with m.If(last["m"] == k):
                    m.d.sync += acc[k].eq(acc[k] + l5in.o_current)

        # ---- NEURON pass --------------------------------------------------------------------
        # stage s1: n_in read; s2: y reads; s2..s4: GateInput; s4..s7: MembraneUnit
        ns = [dict(valid=Signal(name=f"n_s{i}_valid"), n=Signal(NEURON_BITS, name=f"n_s{i}_n"))
              for i in range(5)]
        m.d.sync += [ns[1]["valid"].eq(n_issue), ns[1]["n"].eq(n0)]
        for a, b in zip(ns[1:], ns[2:]):
            m.d.sync += [b[k].eq(a[k]) for k in a]
        in0 = Signal(TID, name="n_s1_in0")
        in1 = Signal(TID, name="n_s1_in1")
        m.d.comb += [in0.eq(rd["n_in"].data[:TID.width]), in1.eq(rd["n_in"].data[TID.width:])]
        has1 = Signal(name="n_s2_has1")
        m.d.sync += has1.eq(in1 >= 0)
        y0, y1 = rd["ty"].data, rd["ty_b"].data
        own3 = Signal(Y_BITS + 5, name="n_s3_own")             # two own-class inputs
        y0s3 = Signal(Y_BITS + 4, name="n_s3_y0")
        m.d.sync += [own3.eq(input_from_y(y0) + Mux(has1, input_from_y(y1), 0)),
                     y0s3.eq(input_from_y(y0))]
        own4 = Signal.like(own3, name="n_s4_own")
        y0s4 = Signal.like(y0s3, name="n_s4_y0")
        m.d.sync += [own4.eq(own3), y0s4.eq(y0s3)]
        m.d.comb += [gate.i_valid.eq(ns[2]["valid"]), gate.i_y.eq(y1)]
        n4 = ns[4]["n"]
        current = Signal(cur_bits, name="n_s4_current")
        with m.If(n4 >= T.L5_BASE):
            for k in range(N_MOVES):
                with m.If(n4 == T.L5_BASE + k):
                    m.d.comb += current.eq(acc[k])
        with m.Elif(n4 >= T.L4_BASE[0]):
            m.d.comb += current.eq(y0s4 + gate.o_current)
        with m.Else():
            m.d.comb += current.eq(own4)
        m.d.comb += [mem.i_valid.eq(ns[4]["valid"]), mem.i_v.eq(rd["nv"].data),
                     mem.i_ref.eq(rd["nref"].data), mem.i_current.eq(current),
                     mem.i_cls.eq(rom(m, n4, n_cls, name="n_s4_cls", width=cls_bits)),
                     mem.i_tag.eq(Cat(n4, rd["act"].data))]
        # write-back, trace (activity.update_trace), raw spike, streaming argmax
        n7 = mem.o_tag[:NEURON_BITS]
        a_old = mem.o_tag[NEURON_BITS:]
        a_dec = Signal(act_bits, name="n_s7_decayed")
        m.d.comb += a_dec.eq(a_old - ((a_old + (1 << fx.act_shift) - 1) >> fx.act_shift))
        a_inc = Signal(act_bits + 1, name="n_s7_inc")
        m.d.comb += a_inc.eq(a_dec + fx.act_inc)
        a_new = Signal(act_bits, name="n_s7_trace")
        m.d.comb += a_new.eq(Mux(mem.o_fired, Mux(a_inc > fx.act_max, fx.act_max, a_inc), a_dec))
        m.d.comb += [wr["nv"].data.eq(mem.o_v), wr["nref"].data.eq(mem.o_ref),
                     wr["act"].data.eq(a_new)]
        for name in ("nv", "nref", "act"):
            m.d.comb += [wr[name].addr.eq(n7), wr[name].en.eq(mem.o_valid)]
        with m.If(mem.o_valid & mem.o_fired):
            m.d.sync += spk.bit_select(n7, 1).eq(1)
        n_cluster = [int(c) if c >= 0 else NO_CLUSTER for c in tb["n_cluster"]]
        c7 = rom(m, n7, n_cluster, name="n_s7_cluster", width=CLUSTER_BITS)
        base_a = Signal(act_bits, name="argmax_base_trace")
        base_n = Signal(NID, name="argmax_base_neuron")
        m.d.comb += [base_a.eq(Mux(c7 == cur_c, best_a, 0)),
                     base_n.eq(Mux(c7 == cur_c, best_n, -1))]
        new_a = Signal(act_bits, name="argmax_new_trace")
        new_n = Signal(NID, name="argmax_new_neuron")
        m.d.comb += [new_a.eq(Mux(a_new > base_a, a_new, base_a)),
                     new_n.eq(Mux(a_new > base_a, n7, base_n))]
        with m.If(mem.o_valid & (c7 != NO_CLUSTER)):
            m.d.sync += [cur_c.eq(c7), best_a.eq(new_a), best_n.eq(new_n),
                         _pick([active[c] for c in range(T.N_CLUSTERS)], c7).eq(new_n)]

        # ---- TERMINAL pass --------------------------------------------------------------------
        t_src = [int(v) for v in tb["t_src"]]
        src_is_rec = rom(m, k0, [int(s < 0) for s in t_src], name="t_s0_from_receptor", width=1)
        src_idx = rom(m, k0, [(-1 - s) if s < 0 else s for s in t_src], name="t_s0_source",
                      width=NEURON_BITS)
        sp0 = Signal(name="t_s0_spike")
        m.d.comb += sp0.eq(Mux(src_is_rec, bank.spikes.bit_select(src_idx, 1),
                               spk_out.bit_select(src_idx, 1)))
        t_cls = [int(v) for v in tb["t_cls"]]
        ts1 = dict(valid=Signal(name="t_s1_valid"), k=Signal(TERM_BITS, name="t_s1_k"),
                   sp=Signal(name="t_s1_spike"), cls=Signal(cls_bits, name="t_s1_cls"))
        m.d.sync += [ts1["valid"].eq(t_issue), ts1["k"].eq(k0), ts1["sp"].eq(sp0),
                     ts1["cls"].eq(rom(m, k0, t_cls, name="t_s0_cls", width=cls_bits))]
        m.d.comb += [syn.i_valid.eq(ts1["valid"]), syn.i_x.eq(rd["tx"].data),
                     syn.i_y.eq(rd["ty"].data), syn.i_u.eq(rd["tu"].data),
                     syn.i_sp.eq(ts1["sp"]), syn.i_cls.eq(ts1["cls"]), syn.i_tag.eq(ts1["k"])]
        m.d.comb += [wr["tx"].data.eq(syn.o_x), wr["ty"].data.eq(syn.o_y),
                     wr["tu"].data.eq(syn.o_u)]
        for name in ("tx", "ty", "tu"):
            m.d.comb += [wr[name].addr.eq(syn.o_tag), wr[name].en.eq(syn.o_valid)]

        # ---- read-port addresses (the passes never overlap) -----------------------------------
        with m.If(ns[1]["valid"]):
            m.d.comb += [rd["ty"].addr.eq(Mux(in0 >= 0, in0, 0)),
                         rd["ty_b"].addr.eq(Mux(in1 >= 0, in1, 0))]
        with m.Elif(l5_issue):
            m.d.comb += rd["ty"].addr.eq(T.T_L5 + j_l5)
        with m.Elif(t_issue):
            m.d.comb += rd["ty"].addr.eq(k0)
        with m.Else():
            m.d.comb += rd["ty"].addr.eq(rb_index)
        for name in ("tx", "tu"):
            m.d.comb += rd[name].addr.eq(Mux(t_issue, k0, rb_index))
        m.d.comb += rd["n_in"].addr.eq(Mux(n_issue, n0, rb_index >> 1))
        for name in ("nv", "nref", "act"):
            m.d.comb += rd[name].addr.eq(Mux(ns[3]["valid"], ns[3]["n"], rb_index))
        with m.If(l5_issue):
            m.d.comb += rd["ase"].addr.eq(j_l5)
        with m.Elif(ctrl.any()):
            m.d.comb += rd["ase"].addr.eq(ep_j)
        with m.Else():
            m.d.comb += rd["ase"].addr.eq(rb_index >> 2)
        for name in ("r_prev", "v_prev"):
            m.d.comb += rd[name].addr.eq(Mux(ctrl.any(), ep_j, rb_index >> 2))

        # ---- CONTROL ------------------------------------------------------------------------
        self._control(m, locals())

        # ---- INIT sweep: every memory word back to its initial value --------------------------
        with m.If(in_init):
            for name, mm in mems.items():
                init = [int(v) for v in mm.init] + [0] * (mm.depth - len(mm.init))
                value = (init[0] if len(set(init)) == 1 else
                         rom(m, init_addr, init, name=f"init_{name}", width=len(wr[name].data)))
                with m.If(init_addr < mm.depth):
                    m.d.comb += [wr[name].addr.eq(init_addr), wr[name].data.eq(value),
                                 wr[name].en.eq((1 << len(wr[name].en)) - 1)]

        # ---- readback -----------------------------------------------------------------------
        self._readback(m, locals())
        return m

    def _control(self, m: Module, s: dict):
        fx, td = self._fixed, self._td
        ctrl, wr, rd = s["ctrl"], s["wr"], s["rd"]
        active, spk, spk_out = s["active"], s["spk"], s["spk_out"]
        map2, map3, cnt2, cnt3 = s["map2"], s["map3"], s["cnt2"], s["cnt3"]
        n_live, t_live, l5_conn, complete = s["n_live"], s["t_live"], s["l5_conn"], s["complete"]
        epoch_at, cut_at, epoch_row, cut_row = (s[k] for k in (
            "epoch_at", "cut_at", "epoch_row", "cut_row"))
        ep_run, ep_j, ep_m, ep_t, ep_chg, ep_l1 = (s[k] for k in (
            "ep_run", "ep_j", "ep_m", "ep_t", "ep_chg", "ep_l1"))
        motor_latch, motor_win, motor_fired, clock = (s[k] for k in (
            "motor_latch", "motor_win", "motor_fired", "clock"))
        f_d, f_sonar, f_follow = s["f_d"], s["f_sonar"], s["f_follow"]
        r_bits, v_bits, epoch_bits = s["r_bits"], s["v_bits"], s["epoch_bits"]
        d_left, d_front, d_right = f_d

        # -- rewards (12), (13) of this tick's frame, for both kinds of movement
        regime = Signal(2, name="turn_regime")              # receptors.turn_regime + 1
        d_side = Mux(f_follow, d_right, d_left)
        d_min = Signal.like(d_front, name="turn_distance")
        m.d.comb += d_min.eq(Mux(d_front < d_side, d_front, d_side))
        m.d.comb += regime.eq(Mux(d_min < fx.turn_near_mm, 0, Mux(d_min > fx.turn_far_mm, 2, 1)))
        r_turn = rom(m, Cat(f_sonar, f_follow, regime), td.turn_reward, name="reward_turn",
                     width=r_bits)
        r_fwd = Signal(r_bits, name="reward_forward")
        m.d.comb += r_fwd.eq(Mux(d_front >= fx.front_far_mm, TD_ONE,
                                 mulc_const(fx.forward_offset_mm + d_front, fx.k_per_mm,
                                            fx.s_per_mm)))

        def reward(mv):
            return Mux(mv == LP.FORWARD, r_fwd, r_turn)

        l1_now = [active[c] for c in T.L1_CLUSTERS]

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
        slots = []
        front, orient = active[T.C_FRONT], active[T.C_ORIENT]
        l1_sources = T.FRONT_NEURONS + T.SIDE_NEURONS[0] + T.SIDE_NEURONS[1]
        for side in range(2):
            q = [dict(valid=Signal(name=f"grow_s{side}_{lay}_valid"),
                      n=Signal(NEURON_BITS, name=f"grow_s{side}_{lay}_n"),
                      in0=Signal(TID, name=f"grow_s{side}_{lay}_in0"),
                      in1=Signal(TID, name=f"grow_s{side}_{lay}_in1"))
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
            # the layer-2-class terminals of the two L1 neurons (topology.l2_terminal_of)
            term_of = [T.l2_terminal_of(n) if n in l1_sources else 0 for n in range(T.N_L1)]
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
            with m.If(ctrl[0]):
                m.d.sync += [q[0]["valid"].eq(grow2), q[1]["valid"].eq(grow3),
                             q[2]["valid"].eq(grow3)]
                with m.If(grow2):
                    m.d.sync += [slot2.eq(c2), c2.eq(c2 + 1),
                                 n_live.bit_select(T.L2_BASE[side] + c2, 1).eq(1),
                                 t_live.bit_select(T.T_L3_L2 + side * T.N_L2 + c2, 1).eq(1),
                                 q[0]["n"].eq(T.L2_BASE[side] + c2),
                                 q[0]["in0"].eq(rom(m, front[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in0", width=TERM_BITS)),
                                 q[0]["in1"].eq(rom(m, sd[:NEURON_BITS], term_of,
                                                    name=f"grow_s{side}_in1", width=TERM_BITS))]
                with m.If(grow3):
                    m.d.sync += [slot3.eq(c3), c3.eq(c3 + 1),
                                 n_live.bit_select(T.L3_BASE[side] + c3, 1).eq(1),
                                 n_live.bit_select(T.L4_BASE[side] + c3, 1).eq(1),
                                 t_live.bit_select(T.T_L4 + side * T.N_L3 + c3, 1).eq(1),
                                 q[1]["n"].eq(T.L3_BASE[side] + c3),
                                 q[1]["in0"].eq(T.T_L3_ORIENT + o_i),
                                 q[1]["in1"].eq(T.T_L3_L2 + side * T.N_L2 + l2_i),
                                 q[2]["n"].eq(T.L4_BASE[side] + c3),
                                 q[2]["in0"].eq(T.T_L4 + side * T.N_L3 + c3),
                                 q[2]["in1"].eq(T.T_GATE + side)]
        assert len(slots) <= schedule.CONTROL_CYCLES - 2
        for i, e in enumerate(slots):
            with m.If(ctrl[1 + i] & e["valid"]):
                m.d.comb += [wr["n_in"].addr.eq(e["n"]),
                             wr["n_in"].data.eq(Cat(e["in0"], e["in1"])), wr["n_in"].en.eq(1)]

        # TD operands (learning.step, first half)
        q_t = Signal(epoch_bits + 1, name="td_t")            # epoch[j, m] + 1
        q_tick = Signal.like(ep_t, name="td_tick")
        q_chg = Signal(name="td_changed")
        q_end = Signal(name="td_epoch_end")
        q_r = Signal(r_bits, name="td_r")
        changed = Cat(*[l1_now[i] != ep_l1[i] for i in range(N_L1_CLUSTERS)]).any()
        with m.If(ctrl[0]):
            m.d.sync += [q_t.eq(epoch_at[ep_j][ep_m] + 1), q_tick.eq(ep_t + 1),
                         q_chg.eq(ep_chg | changed),
                         q_end.eq(ep_run & (ep_t + 1 == fx.epoch_ticks)), q_r.eq(reward(ep_m))]

        # -- CTRL1: V(St) (14) ------------------------------------------------------------------
        ase_w, rp_w, vp_w = rd["ase"].data, rd["r_prev"].data, rd["v_prev"].data
        q_v = Signal(signed(v_bits), name="td_v")
        q_vp = Signal(signed(v_bits), name="td_v_prev")
        q_ase = [Signal(ASE_BITS, name=f"td_ase_{T.L5_NAMES[k]}") for k in range(N_MOVES)]
        rp_m = Signal(r_bits, name="td_r_prev")
        m.d.comb += rp_m.eq(_pick(_lanes(rp_w, r_bits, N_MOVES), ep_m))
        with m.If(ctrl[1]):
            m.d.sync += q_vp.eq(_pick(_lanes(vp_w, v_bits, N_MOVES), ep_m).as_signed())
            m.d.sync += [q_ase[k].eq(ase_w.word_select(k, ASE_BITS)) for k in range(N_MOVES)]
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
            with m.If(ep_m == k):
                m.d.comb += ase_m.eq(q_ase[k])
        a_raw = Signal(signed(signed_bits(*td.ase_raw)), name="td_ase_raw")
        m.d.comb += a_raw.eq(ase_m + _mulc(q_delta, fx.k_eta, fx.s_eta))
        q_a = Signal(ASE_BITS, name="td_ase_new")
        with m.If(ctrl[3]):
            m.d.sync += q_a.eq(Mux(a_raw < 0, 0, Mux(a_raw > fx.ase_max, fx.ase_max, a_raw)))

        # -- CTRL4: commit the epoch (learning.step, _finish) ---------------------------------
        with m.If(ctrl[4] & ep_run):
            m.d.sync += [ep_t.eq(q_tick), ep_chg.eq(q_chg)]
            with m.If(q_end):
                m.d.comb += [wr["ase"].addr.eq(ep_j), wr["r_prev"].addr.eq(ep_j),
                             wr["v_prev"].addr.eq(ep_j),
                             wr["ase"].data.eq(Cat(*[q_a] * N_MOVES)),
                             wr["r_prev"].data.eq(Cat(*[q_r] * N_MOVES)),
                             wr["v_prev"].data.eq(Cat(*[q_v] * N_MOVES))]
                for name in ("ase", "r_prev", "v_prev"):
                    m.d.comb += wr[name].en.eq(1 << ep_m)
                # epoch[j, m] = t and the finish of a movement
                e_new = [Mux(ep_m == k, q_t, epoch_at[ep_j][k]) for k in range(N_MOVES)]
                a_new = [Mux(ep_m == k, q_a, q_ase[k]) for k in range(N_MOVES)]
                m.d.sync += epoch_at[ep_j][ep_m].eq(q_t)
                with m.If(q_t == fx.epochs):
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

        # -- CTRL5: start (or resume) a learning movement -------------------------------------
        perms = [LP.PERMUTATIONS[o] for o in self._orders]
        cand = []
        for side in range(2):
            n = winner[side]
            j = Signal(J_BITS, name=f"start_j_{side}")
            m.d.comb += j.eq(n - T.L4_BASE[0])
            ok = Signal(name=f"start_ok_{side}")
            m.d.comb += ok.eq((n >= 0) & spk.bit_select(n[:NEURON_BITS], 1)
                              & l5_conn.bit_select(j, 1) & ~complete.bit_select(j, 1))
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
        with m.If(ctrl[5] & ~ep_run & s_ok):
            with m.If(epoch_at[s_j][s_m] == 0):                       # td.start
                m.d.comb += [wr["r_prev"].addr.eq(s_j), wr["v_prev"].addr.eq(s_j),
                             wr["r_prev"].data.eq(Cat(*[reward(s_m)] * N_MOVES)),
                             wr["v_prev"].data.eq(Cat(*[Const(fx.v0, signed(v_bits))] * N_MOVES)),
                             wr["r_prev"].en.eq(1 << s_m), wr["v_prev"].en.eq(1 << s_m)]
            m.d.sync += [ep_run.eq(1), ep_j.eq(s_j), ep_m.eq(s_m), ep_t.eq(0), ep_chg.eq(0),
                         motor_latch.eq(1 << s_m), motor_win.eq(0)]
            m.d.sync += [ep_l1[i].eq(l1_now[i]) for i in range(N_L1_CLUSTERS)]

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
        with m.If(ctrl[6]):
            m.d.sync += [motor_win.eq(w2), motor_fired.eq(f1), motor_latch.eq(l2_),
                         self.motor.eq(Mux(ep_run, 1 << ep_m, l2_)), clock.eq(clock + 1)]
            for ok, j in conn:
                with m.If(ok):
                    m.d.sync += [l5_conn.bit_select(j, 1).eq(1),
                                 t_live.bit_select(T.T_L5 + j, 1).eq(1),
                                 epoch_row[j].eq(0), cut_row[j].eq(0)]
        # the ASE words of the new connections: left in CTRL6, right in CTRL7 (ctrl[7])
        for side, (ok, j) in enumerate(conn):
            # ok is re-evaluated in CTRL7 against the updated l5_conn: latch it in CTRL6
            ok_q = Signal(name=f"connect_pending_{side}")
            j_q = Signal(J_BITS, name=f"connect_pending_j_{side}")
            with m.If(ctrl[6]):
                m.d.sync += [ok_q.eq(ok), j_q.eq(j)]
            step = ctrl[6] if side == 0 else ctrl[7]
            ok_use, j_use = (ok, j) if side == 0 else (ok_q, j_q)
            with m.If(step & ok_use):
                m.d.comb += [wr["ase"].addr.eq(j_use),
                             wr["ase"].data.eq(Cat(*[Const(fx.ase_init, ASE_BITS)] * N_MOVES)),
                             wr["ase"].en.eq((1 << N_MOVES) - 1)]

    def _readback(self, m: Module, s: dict):
        rb_index, rb_region = s["rb_index"], s["rb_region"]
        rd, bank = s["rd"], s["bank"]
        w = self._rb_width
        tb = self._tables
        region_q = Signal(REGION_BITS, name="rb_region_q")
        index_q = Signal(INDEX_BITS, name="rb_index_q")
        reg_q = Signal(w, name="rb_register_q")
        m.d.sync += [region_q.eq(rb_region), index_q.eq(rb_index)]
        j = rb_index >> 2
        mv = rb_index[:2]

        reg_sources = {
            "rec_phase": _pick([s["bank"].phase[i] for i in range(len(T.RECEPTORS))], rb_index),
            "t_live": s["t_live"].bit_select(rb_index, 1),
            "t_src": rom(m, rb_index, [int(v) & 0xFF for v in tb["t_src"]], name="rb_t_src",
                         width=TID.width).as_signed(),
            "t_cls": rom(m, rb_index, [int(v) for v in tb["t_cls"]], name="rb_t_cls"),
            "n_live": s["n_live"].bit_select(rb_index, 1),
            "n_cls": rom(m, rb_index, [int(v) for v in tb["n_cls"]], name="rb_n_cls"),
            "spk_out": s["spk_out"].bit_select(rb_index, 1),
            "active": _pick([s["active"][i] for i in range(T.N_CLUSTERS)], rb_index),
            "map2": _pick([s["map2"][i] for i in range(2 * T.N_L2)], rb_index),
            "cnt2": _pick([s["cnt2"][i] for i in range(2)], rb_index),
            "map3": _pick([s["map3"][i] for i in range(2 * T.N_L3)], rb_index),
            "cnt3": _pick([s["cnt3"][i] for i in range(2)], rb_index),
            "l5_conn": s["l5_conn"].bit_select(rb_index, 1),
            "complete": s["complete"].bit_select(rb_index, 1),
            "order": rom(m, rb_index, list(self._orders), name="rb_order"),
            "epoch": s["epoch_at"][j][mv], "cut": s["cut_at"][j][mv],
            "clock": s["clock"],
        }
        ep_vals = [s["ep_run"], s["ep_j"], s["ep_m"], s["ep_t"], s["ep_chg"]] + [
            s["ep_l1"][i] for i in range(N_L1_CLUSTERS)]
        motor_vals = [s["motor_latch"], s["motor_win"], s["motor_fired"]]
        with m.Switch(rb_region):
            for name, src in reg_sources.items():
                with m.Case(REGION[name].number):
                    m.d.sync += reg_q.eq(src)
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
        mem_sources = {
            "tx": rd["tx"].data, "ty": rd["ty"].data, "tu": rd["tu"].data,
            "nv": rd["nv"].data, "nref": rd["nref"].data, "act": rd["act"].data,
            "n_in": rd["n_in"].data.word_select(index_q[0], TID.width).as_signed(),
            "ase": _pick(_lanes(rd["ase"].data, ASE_BITS, N_MOVES), index_q[:2]),
            "r_prev": _pick(_lanes(rd["r_prev"].data, self._td.r_bits, N_MOVES), index_q[:2]),
            "v_prev": _pick(_lanes(rd["v_prev"].data, self._td.v_bits, N_MOVES),
                            index_q[:2]).as_signed(),
        }
        with m.Switch(region_q):
            for name, src in mem_sources.items():
                with m.Case(REGION[name].number):
                    m.d.comb += self.rb_data.eq(src)
            with m.Default():
                m.d.comb += self.rb_data.eq(reg_q)
