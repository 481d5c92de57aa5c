# amaranth: UnusedElaboratable=no
"""The lane controller's blocks (`hdl.lane`) against their golden functions, one at a time, in
Amaranth's simulator: every output of every vector is compared, the mismatches are counted and
the count must be 0 (as in `cocotb_tests/test_synapse.py`).

* `TurnRegime` on all its inputs: every (d_left, d_front, d_right, follow) of an instance with
  5-bit distances; the controller's instances on every distance against the bounds; every
  combination of the layer-1 actives, the follow side, the distances' regime, the running flag
  and the latched regime;
* `Reward` on all its inputs (d_front; sonar x follow x regime x running x start value);
* `Motor` on random tick sequences (starts, forward stops, layer-5 spikes) against
  `model.blocks.motor.step`;
* `TD` on random epochs (j, m, t, r_prev, v_prev, ASE words) against `model.golden.td.epoch`
  and `model.golden.td.start`, through real memories;
* `Activity` on random trace streams over several ticks against
  `model.blocks.activity.find_active` (with and without hysteresis) and `gate_layer4`;
* `Growth` (with the controller's `Memories`) on random actives and gated spikes against
  `model.blocks.selforg.grow` and `connect_layer5`, the slot words and maps included;
* `Episode` with the other control steps (`TD`, `Reward`, `TurnRegime`, `Growth`, `Motor`, the
  memories) on random situations against the kernel's `selforg.grow`, `learning.step`,
  `selforg.connect_layer5` and `motor.step`;
* the passes on random states of random grown networks, through the memories: `TerminalPass`
  against `golden.synapse.step`, `NeuronPass` against the kernel's input currents,
  `golden.neuron.step` and `update_trace`, `L5Pass` against the sum of `input_l5` over
  `transmit_mask`;
* `Memories`: the INIT sweep, and which client a port serves;
* `Readback`: every address of every region of a grown golden state put into its inputs and the
  memories, against `hdl.verilated.probe.golden_state`;
* `Sequencer` on random live counts against `hdl.schedule` (init_cycles, cycles_per_tick, the
  groups of each pass, the control steps' cycles).

The whole controller is held to the golden model tick by tick by `cocotb_tests/test_controller.py`.
"""

from __future__ import annotations

import random
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from amaranth.hdl import Const, Module, Shape, Signal
from amaranth.lib import data
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import flipped
from amaranth.sim import Simulator

from cocotb_tests.stimulus import CONFIGS
from hdl import controller as ctl
from hdl import schedule
from hdl.lane import common
from hdl.lane.activity import Activity
from hdl.lane.control import wire_control_steps
from hdl.lane.episode import Episode
from hdl.lane.growth import Growth
from hdl.lane.l5_pass import L5Pass
from hdl.lane.memories import Geometry, Memories, join
from hdl.lane.motor import Motor
from hdl.lane.neuron_pass import NeuronPass
from hdl.lane.readback import Readback
from hdl.lane.regime import TurnRegime
from hdl.lane.reward import Reward
from hdl.lane.sequencer import Sequencer, base_shape, group_shape
from hdl.lane.td import TD
from hdl.lane.terminal_pass import TerminalPass
from hdl.receptors import ReceptorBank
from model import golden
from model import topology as T
from model.blocks import activity, learning, motor, receptors, selforg
from model.controller import GoldenController, golden_constants, initial_state, new_hold
from model.fixed import ONE, derive
from model.frame import SensorFrame

# configurations whose blocks differ: the regime's variants (default: regime latched at the
# start; variants_boundary: also the layer-1 regime), the turn scored from the start (default)
# or not (learning_stress), hysteresis 2048 / 8 / none
NAMES = ("default", "learning_stress", "variants_boundary")
SEED = 1


def fixed(name):
    return derive(CONFIGS[name])


def run(dut, bench, clocked=False):
    sim = Simulator(dut)
    if clocked:
        sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()


# ---- TurnRegime ---------------------------------------------------------------------------------

def _regime_bench(fx, vectors):
    """``regime`` (turn_regime + 1) of TurnRegime(fx) for each (d_left, d_front, d_right,
    follow), against `receptors.turn_regime`; the mismatches."""
    C = golden_constants(fx)
    dut = TurnRegime(fixed=fx)
    bad = []

    async def bench(ctx):
        for dl, df, dr, f in vectors:
            ctx.set(dut.d_left, dl)
            ctx.set(dut.d_front, df)
            ctx.set(dut.d_right, dr)
            ctx.set(dut.follow, f)
            want = receptors.turn_regime(np.array([dl, df, dr, 0, f], np.int64), C) + 1
            if ctx.get(dut.regime) != want:
                bad.append(((dl, df, dr, f), ctx.get(dut.regime), want))
    run(dut, bench)
    return bad


@pytest.mark.parametrize("name", ("default", "variants_boundary"))
def test_turn_regime_every_input(name):
    """Every input of the distance regime: all (d_left, d_front, d_right, follow) of an instance
    whose distances are 5 bits (d_max_mm 31, the bounds 10 / 20 mm: the block is generated from
    FixedParams, so its logic is this one's at other widths and bounds)."""
    fx = replace(fixed(name), d_max_mm=31, turn_near_mm=10, turn_far_mm=20)
    vectors = [(dl, df, dr, f) for f in (0, 1) for dl in range(32) for df in range(32)
               for dr in range(32)]
    bad = _regime_bench(fx, vectors)
    assert not bad, (len(bad), bad[:10])


@pytest.mark.parametrize("name", ("default", "variants_boundary"))
def test_turn_regime_every_distance(name):
    """The controller's own instance: every d_front 0..d_max_mm against follow-side distances at
    the bounds, the ends and random ones, and every follow-side distance against such fronts,
    both sides (the other side random)."""
    fx = fixed(name)
    d_max, near, far = fx.d_max_mm, fx.turn_near_mm, fx.turn_far_mm
    rng = random.Random(SEED)
    marks = sorted({0, 1, near - 1, near, near + 1, far - 1, far, far + 1, d_max - 1, d_max}
                   | {rng.randrange(d_max + 1) for _ in range(4)})
    vectors = []
    for f in (0, 1):
        for d in range(d_max + 1):
            for mk in marks:
                for front, side in ((d, mk), (mk, d)):
                    other = rng.randrange(d_max + 1)
                    dl, dr = (other, side) if f else (side, other)
                    vectors.append((dl, front, dr, f))
    bad = _regime_bench(fx, vectors)
    assert not bad, (len(bad), bad[:10])


def _l1_values():
    """Every value of the layer-1 actives the regime reads: none or one of the members."""
    return ([-1] + list(T.FRONT_NEURONS), [-1] + list(T.SIDE_NEURONS[0]),
            [-1] + list(T.SIDE_NEURONS[1]))


@pytest.mark.parametrize("name", ("default", "variants_boundary"))
def test_turn_regime_layer1_and_latched(name):
    """``regime_now`` and ``used`` on every combination of the layer-1 actives (front, left,
    right), the follow side, the distances' regime, the running flag and the latched regime,
    against `layer1_regime` and `learning.step`'s choice."""
    fx = fixed(name)
    C = golden_constants(fx)
    dut = TurnRegime(fixed=fx)
    # a distance of each regime (d_front = d_side = d)
    dists = {-1: fx.turn_near_mm - 1, 0: fx.turn_near_mm, 1: fx.turn_far_mm + 1}
    fronts, lefts, rights = _l1_values()
    rng = random.Random(SEED)
    bad = []

    async def bench(ctx):
        n = 0
        for fr in fronts:
            for le in lefts:
                for ri in rights:
                    for f in (0, 1):
                        for reg, d in dists.items():
                            for ran in (0, 1):
                                for latched in (-1, 0, 1):
                                    orient = rng.choice([-1] + list(T.ORIENT_NEURONS))
                                    frame = np.array([d, d, d, 0, f], np.int64)
                                    assert receptors.turn_regime(frame, C) == reg
                                    active = np.full(T.N_CLUSTERS, -1, np.int64)
                                    for c, v in zip(T.L1_CLUSTERS, (fr, le, ri, orient)):
                                        active[c] = v
                                    S = SimpleNamespace(active=active)
                                    now = reg
                                    if fx.regime_from_layer1:
                                        now = learning.layer1_regime.py_func(S, f, reg)
                                    used = latched if ran and fx.regime_from_start else now
                                    for k, port in (("d_left", dut.d_left),
                                                    ("d_front", dut.d_front),
                                                    ("d_right", dut.d_right)):
                                        ctx.set(port, d)
                                    ctx.set(dut.follow, f)
                                    if fx.regime_from_layer1:
                                        for i, v in enumerate((fr, le, ri, orient)):
                                            ctx.set(dut.l1[i], v)
                                    if fx.regime_from_start:
                                        ctx.set(dut.ran, ran)
                                        ctx.set(dut.latched, latched + 1)
                                    got = (ctx.get(dut.regime) - 1, ctx.get(dut.regime_now) - 1,
                                           ctx.get(dut.used) - 1)
                                    n += 1
                                    if got != (reg, now, used):
                                        bad.append((fr, le, ri, f, reg, ran, latched, got,
                                                    (reg, now, used)))
        assert n == len(fronts) * len(lefts) * len(rights) * 2 * 3 * 2 * 3
    run(dut, bench)
    assert not bad, bad[:10]


# ---- Reward -------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
def test_reward_every_input(name):
    """``forward`` for every d_front; ``turn``, ``turn_start`` and ``value`` for every sonar,
    follow side, regime, running flag and start value, against `golden.td.reward` of
    `turn_value` (and `value_from_start` with turn_from_start)."""
    fx = fixed(name)
    C = golden_constants(fx)
    td = ctl.td_ranges(fx)
    dut = Reward(fixed=fx, td=td)
    frame = np.zeros(5, np.int64)
    bad = []

    async def bench(ctx):
        for d in range(fx.d_max_mm + 1):
            frame[1] = d
            ctx.set(dut.d_front, d)
            want = int(golden.td.reward(learning.FORWARD, frame, 0, C))
            if ctx.get(dut.forward) != want:
                bad.append(("forward", d, ctx.get(dut.forward), want))
        ctx.set(dut.d_front, 0)
        for sonar in range(16):
            for f in (0, 1):
                for reg in (-1, 0, 1):
                    v_abs = int(receptors.turn_value(sonar, f, reg, C.turn_ideal_toward,
                                                     C.turn_ideal_away))
                    for ran in (0, 1):
                        for start in range(receptors.TURN_VALUE_MAX + 1):
                            ctx.set(dut.sonar, sonar)
                            ctx.set(dut.follow, f)
                            ctx.set(dut.regime, reg + 1)
                            value = v_abs
                            if fx.turn_from_start:
                                ctx.set(dut.ran, ran)
                                ctx.set(dut.start_value, start)
                                if ran:
                                    value = int(learning.value_from_start(v_abs, start))
                            elif ran or start:
                                continue
                            r_start = (learning.TURN_KEPT if fx.turn_from_start else v_abs)
                            want = (int(golden.td.reward(learning.LEFT, frame, value, C)),
                                    int(golden.td.reward(learning.LEFT, frame, r_start, C)))
                            got = (ctx.get(dut.turn), ctx.get(dut.turn_start))
                            if fx.turn_from_start and ctx.get(dut.value) != v_abs:
                                bad.append(("value", sonar, f, reg, ctx.get(dut.value), v_abs))
                            if got != want:
                                bad.append(("turn", sonar, f, reg, ran, start, got, want))
    run(dut, bench)
    assert not bad, bad[:10]


# ---- Motor --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ("default", "learning_stress"))
def test_motor_random_ticks(name):
    """Random ticks: a forward stop (CTRL4), a movement start (CTRL5), then `motor.step` with
    random layer-5 spikes (CTRL6); S.motor and the command compared after every tick."""
    fx = fixed(name)
    C = golden_constants(fx)
    assert not fx.persist_l1
    dut = Motor(fixed=fx)
    rng = random.Random(SEED)
    S = SimpleNamespace(motor=np.zeros(3, np.int64), ep=np.zeros(9, np.int64),
                        active=np.full(T.N_CLUSTERS, -1, np.int64))
    H = np.zeros(12, np.int64)
    spk = np.zeros(T.N_NEURONS, np.int64)
    bad = []

    async def bench(ctx):
        for tick in range(3000):
            stop = rng.random() < 0.05
            start = rng.random() < 0.05
            m_start = rng.randrange(3)
            fired = rng.choice((0, 0, 0, 0, 1, 2, 4, 3, 5, 6, 7))
            S.ep[0], S.ep[2] = rng.random() < 0.3, rng.randrange(3)
            for k in range(3):
                spk[T.L5_BASE + k] = (fired >> k) & 1
            if stop:                    # learning.step: the forward stop
                S.motor[0] = 0
            if start:                   # learning.step: a movement starts
                S.motor[0], S.motor[1] = 1 << m_start, 0
            want_cmd = motor.step.py_func(S, H, spk, C)
            ctx.set(dut.stop, stop)
            await ctx.tick()
            ctx.set(dut.stop, 0)
            ctx.set(dut.start, start)
            ctx.set(dut.start_m, m_start)
            await ctx.tick()
            ctx.set(dut.start, 0)
            ctx.set(dut.fired, fired)
            ctx.set(dut.ep_run, int(S.ep[0]))
            ctx.set(dut.ep_m, int(S.ep[2]))
            ctx.set(dut.step, 1)
            await ctx.tick()
            ctx.set(dut.step, 0)
            got = (ctx.get(dut.motor_latch), ctx.get(dut.motor_win), ctx.get(dut.motor_fired),
                   ctx.get(dut.motor))
            want = (int(S.motor[0]), int(S.motor[1]), int(S.motor[2]), int(want_cmd))
            if got != want:
                bad.append((tick, got, want))
    run(dut, bench, clocked=True)
    assert not bad, bad[:10]


# ---- TD -----------------------------------------------------------------------------------------

class _TdHarness:
    """`TD` with real memories serving its requests (ASE banks, r_prev, v_prev)."""

    def __init__(self, fx, td, lanes, ase, r_prev, v_prev):
        self.geo = geo = Geometry.of(fx, lanes, td.r_bits, td.v_bits)
        self.dut = TD(fixed=fx, td=td, geometry=geo)
        m = self.m = Module()
        m.submodules.td = dut = self.dut
        P = lanes
        items = ase.reshape(-1)            # item 3 l + m (connection slot l = j here)
        depth = geo.depths["ase"]
        self.ase = [Memory(shape=geo.widths["ase"], depth=depth,
                           init=[int(v) for v in items[b::P]] + [0] * (depth - len(items[b::P])))
                    for b in range(P)]
        r_bits, v_bits = td.r_bits, td.v_bits

        def pack(rows, bits):
            return [sum((int(v) & ((1 << bits) - 1)) << (bits * k) for k, v in enumerate(row))
                    for row in rows]
        self.r_prev = Memory(shape=geo.widths["r_prev"], depth=T.N_L4, init=pack(r_prev, r_bits))
        self.v_prev = Memory(shape=geo.widths["v_prev"], depth=T.N_L4, init=pack(v_prev, v_bits))
        for i, mm in enumerate(self.ase):
            m.submodules[f"ase_{i}"] = mm
        m.submodules.r_prev, m.submodules.v_prev = self.r_prev, self.v_prev
        mem = dut.mem
        for b, mm in enumerate(self.ase):
            self._serve(mm, mem.ase_rd[b], mem.ase_wr[b])
        for mm, rd, wr, g in ((self.r_prev, mem.r_prev_rd, mem.r_prev_wr, r_bits),
                              (self.v_prev, mem.v_prev_rd, mem.v_prev_wr, v_bits)):
            self._serve(mm, rd, wr, g)

    def _serve(self, mm, rd, wr, granularity=None):
        m = self.m
        rp = mm.read_port()
        wp = mm.write_port(granularity=granularity)
        with m.If(rd.en):
            m.d.comb += rp.addr.eq(rd.addr)
        m.d.comb += [rd.data.eq(rp.data), wp.addr.eq(wr.addr), wp.data.eq(wr.data),
                     wp.en.eq(wr.en)]


@pytest.mark.parametrize("name,lanes", [("default", 1), ("learning_stress", 4)])
def test_td_random_epochs(name, lanes):
    """Random epochs: the episode (j, m) at epoch t with random r_prev, v_prev and ASE words;
    CTRL0-4 run, then a first start of another (j', m') in CTRL5; the outputs and the memories
    against `golden.td.epoch` and `golden.td.start`."""
    fx = fixed(name)
    C = golden_constants(fx)
    td = ctl.td_ranges(fx)
    rng = np.random.default_rng(SEED)
    bad = []
    for trial in range(12):
        r_lo, r_hi = td.reward
        v_lo, v_hi = td.v_prev
        ase = rng.integers(0, fx.ase_max + 1, (T.N_L4, 3))
        ase[rng.random((T.N_L4, 3)) < 0.1] = 0
        ase[rng.random((T.N_L4, 3)) < 0.1] = fx.ase_max
        r_prev = rng.integers(r_lo, r_hi + 1, (T.N_L4, 3))
        v_prev = rng.integers(v_lo, v_hi + 1, (T.N_L4, 3))
        h = _TdHarness(fx, td, lanes, ase, r_prev, v_prev)
        dut = h.dut
        cases = []
        for _ in range(8):
            j, mv = int(rng.integers(T.N_L4)), int(rng.integers(3))
            t = int(rng.integers(1, fx.epochs + 1))
            frame = np.array([0, int(rng.integers(fx.d_max_mm + 1)), 0, 0, 0], np.int64)
            value = int(rng.integers(receptors.TURN_VALUE_MAX + 1))
            cases.append((j, mv, t, frame, value, int(rng.integers(T.N_L4)),
                          int(rng.integers(3))))

        async def bench(ctx):
            S = initial_state(np.int64, ONE, SEED,    # a State: the TD steps are compiled
                              away_first=bool(fx.away_first))
            S.ase[...], S.r_prev[...], S.v_prev[...] = ase, r_prev, v_prev
            for j, mv, t, frame, value, j2, m2 in cases:
                before = S.ase[j].copy()
                r, _ = golden.td.epoch.py_func(S, j, mv, t, frame, value, C)
                r_fwd = int(golden.td.reward(learning.FORWARD, frame, value, C))
                r_turn = int(golden.td.reward(learning.LEFT, frame, value, C))
                ctx.set(dut.j, j)
                ctx.set(dut.m, mv)
                ctx.set(dut.l, j)
                ctx.set(dut.forward, r_fwd)
                ctx.set(dut.turn, r_turn)
                ctx.set(dut.turn_start, r_turn)
                for step in range(5):
                    ctx.set(dut.ctrl, 1 << step)
                    if step == 1:
                        ctx.set(dut.t, t)
                    ctx.set(dut.commit, step == 4)
                    await ctx.tick()
                got = (ctx.get(dut.r), ctx.get(dut.v), ctx.get(dut.ase_new),
                       [ctx.get(dut.ase[k]) for k in range(3)])
                want = (int(r), int(S.v_prev[j, mv]), int(S.ase[j, mv]),
                        [int(v) for v in before])
                if got != want:
                    bad.append((trial, j, mv, t, got, want))
                # a first start (td.start) of (j2, m2)
                golden.td.start.py_func(S, j2, m2, frame, value, C)
                ctx.set(dut.commit, 0)
                ctx.set(dut.ctrl, 1 << 5)
                ctx.set(dut.start, 1)
                ctx.set(dut.start_j, j2)
                ctx.set(dut.start_m, m2)
                await ctx.tick()
                ctx.set(dut.start, 0)
                ctx.set(dut.ctrl, 0)
                await ctx.tick()
            # the memories hold the golden arrays
            P = lanes
            words = [[ctx.get(h.ase[b].data[a]) for a in range(h.geo.depths["ase"])]
                     for b in range(P)]
            got_ase = np.array([words[i % P][i // P] for i in range(3 * T.N_L4)])
            rb, vb = td.r_bits, td.v_bits
            got_r = np.array([[(ctx.get(h.r_prev.data[j]) >> (rb * k)) & ((1 << rb) - 1)
                               for k in range(3)] for j in range(T.N_L4)])
            got_v = np.array([[(ctx.get(h.v_prev.data[j]) >> (vb * k)) & ((1 << vb) - 1)
                               for k in range(3)] for j in range(T.N_L4)])
            got_v -= (got_v >> (vb - 1)) << vb
            for what, a, b in (("ase", got_ase, S.ase.reshape(-1)), ("r_prev", got_r, S.r_prev),
                               ("v_prev", got_v, S.v_prev)):
                if not np.array_equal(a, b):
                    bad.append((trial, what, np.argwhere(a != b)[:4].tolist()))
        run(h.m, bench, clocked=True)
    assert not bad, bad[:10]


# ---- Activity -----------------------------------------------------------------------------------

@pytest.mark.parametrize("name,lanes", [("default", 1), ("learning_stress", 4),
                                        ("variants_boundary", 2)])
def test_activity_random_ticks(name, lanes):
    """Random ticks of a random grown network: every live neuron's new trace streamed in slot
    order, P per cycle (as the neuron pass writes them back), then CTRL0; ``active`` and
    ``spk_out`` against `find_active` (last tick's active neurons the incumbents) and
    `gate_layer4`."""
    fx = fixed(name)
    C = golden_constants(fx)
    dut = Activity(fixed=fx, lanes=lanes, fixed_neurons=ctl.FIXED_NEURONS)
    rng = np.random.default_rng(SEED)
    n_live = np.asarray(ctl._INITIAL.n_live).copy()
    grown = [n for n in range(T.N_NEURONS) if not n_live[n]]
    n_live[rng.choice(grown, len(grown) // 2, replace=False)] = 1
    # slots: the fixed neurons first, then the grown ones in index order (growth order)
    slots = list(ctl.FIXED_NEURONS) + [n for n in range(T.N_NEURONS)
                                       if n_live[n] and n not in ctl.FIXED_NEURONS]
    cluster = [int(c) for c in T.static_tables()["n_cluster"]]
    active = np.full(T.N_CLUSTERS, -1, np.int64)
    act = np.zeros(T.N_NEURONS, np.int64)
    bad = []

    async def bench(ctx):
        for tick in range(60):
            # traces: mostly small changes, sometimes ties and zeros
            for n in slots:
                r = rng.random()
                if r < 0.1:
                    act[n] = 0
                elif r < 0.2:
                    act[n] = act[slots[int(rng.integers(len(slots)))]]
                else:
                    act[n] = int(np.clip(act[n] + rng.integers(-20, 21), 0, fx.act_max))
            spk = rng.integers(0, 2, T.N_NEURONS) * n_live
            activity.find_active.py_func(active, n_live, act, C)
            want_out = spk.copy()
            activity.gate_layer4.py_func(want_out, active, spk)
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            for g in range(0, len(slots), lanes):
                for i in range(lanes):
                    c = dut.candidates[i]
                    ok = g + i < len(slots) and cluster[slots[g + i]] >= 0
                    n = slots[g + i] if g + i < len(slots) else 0
                    ctx.set(c.valid, ok)
                    ctx.set(c.cluster, cluster[n] if ok else common.NO_CLUSTER)
                    ctx.set(c.trace, int(act[n]))
                    ctx.set(c.neuron, n)
                await ctx.tick()
            for i in range(lanes):
                ctx.set(dut.candidates[i].valid, 0)
            ctx.set(dut.spk, int(sum(int(v) << k for k, v in enumerate(spk))))
            ctx.set(dut.gate, 1)
            await ctx.tick()
            ctx.set(dut.gate, 0)
            got = [ctx.get(dut.active[c]) for c in range(T.N_CLUSTERS)]
            got_out = ctx.get(dut.spk_out)
            want_bits = sum(int(v) << k for k, v in enumerate(want_out))
            if got != [int(v) for v in active] or got_out != want_bits:
                bad.append((tick, got, list(active)))
    run(dut, bench, clocked=True)
    assert not bad, bad[:5]


# ---- Growth -------------------------------------------------------------------------------------

def _memories(fx, td, lanes):
    """The controller's `Memories` at P = lanes, as `hdl.controller.Controller` fills it."""
    geo = Geometry.of(fx, lanes, td.r_bits, td.v_bits)
    t_fixed = list(ctl.FIXED_TERMINALS)
    tb = T.static_tables()

    def slot(k):
        return t_fixed.index(int(k)) if k >= 0 else -1
    none = ctl.slot_word(-1, -1, 0)
    words = [ctl.slot_word(slot(tb["n_in"][n][0]), slot(tb["n_in"][n][1]), n)
             for n in ctl.FIXED_NEURONS]
    words += [none] * (T.N_NEURONS - len(words))
    return geo, Memories(geometry=geo, ase_init=fx.ase_init,
                         t_infos=[ctl.term_info(k) for k in t_fixed], slot_words=words,
                         empty_word=none, t_fixed=t_fixed, n_fixed=ctl.FIXED_NEURONS)


def _random_actives(rng, S):
    """Active neurons as the golden model can have them: none or a live member of each
    cluster (the layer-4 winners, the layer-2 clusters: a grown neuron)."""
    active = np.full(T.N_CLUSTERS, -1, np.int64)
    for c in range(T.N_CLUSTERS):
        _, base, size = T.CLUSTERS[c]
        live = [n for n in range(base, base + size) if S.n_live[n]]
        if live and rng.random() < 0.7:
            active[c] = live[int(rng.integers(len(live)))]
    return active


@pytest.mark.parametrize("lanes", (1, 4))
def test_growth_random_ticks(lanes):
    """Random actives and gated spikes, tick by tick, CTRL0-6: `selforg.grow` and
    `selforg.connect_layer5` on the golden state; the live bits, maps, counts and connections,
    and in the memories the slot words (n_in through the slot maps), the terminal info words and
    the connection slot maps."""
    fx = fixed("default")
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    dut = Growth(geometry=geo, n_live=np.asarray(ctl._INITIAL.n_live),
                 t_live=np.asarray(ctl._INITIAL.t_live), t_fixed=ctl.FIXED_TERMINALS,
                 term_infos=[ctl.term_info(k) for k in range(T.N_TERMINALS)])
    m = Module()
    m.submodules.growth, m.submodules.memories = dut, mems
    join(m, dut.mem, mems.growth)
    S = initial_state(np.int64, ONE, 0, away_first=bool(fx.away_first))
    rng = np.random.default_rng(SEED)
    P = lanes
    bad = []

    def bits(v, n, width=1, signed=False):
        out = [(v >> (width * i)) & ((1 << width) - 1) for i in range(n)]
        return [x - (1 << width) if signed and x >> (width - 1) else x for x in out]

    async def bench(ctx):
        words = {}

        def memory(name):
            mm = mems.elaborated[name]
            return [ctx.get(mm.data[i]) for i in range(mm.depth)]
        for tick in range(150):
            S.active[:] = _random_actives(rng, S)
            spk = rng.integers(0, 2, T.N_NEURONS)
            for side in range(2):
                w = S.active[T.C_L4[side]]
                for n in range(T.L4_BASE[side], T.L4_BASE[side] + T.N_L3):
                    spk[n] = spk[n] if n == w else 0
            S.spk_out[:] = spk
            before = S.l5_conn.copy()
            selforg.grow.py_func(S)
            selforg.connect_layer5.py_func(S, fx.ase_init)
            for c in range(T.N_CLUSTERS):
                ctx.set(dut.active[c], int(S.active[c]))
            ctx.set(dut.spk_out, sum(int(v) << n for n, v in enumerate(spk)))
            connected = []
            for k in range(7):
                ctx.set(dut.ctrl, 1 << k)
                if k == 6:
                    connected = [int(ctx.get(c.j)) for c in dut.connect if ctx.get(c.ok)]
                await ctx.tick()
            ctx.set(dut.ctrl, 0)
            await ctx.tick()
            got = dict(n_live=bits(ctx.get(dut.n_live), T.N_NEURONS),
                       t_live=bits(ctx.get(dut.t_live), T.N_TERMINALS),
                       l5_conn=bits(ctx.get(dut.l5_conn), T.N_L4),
                       map2=[ctx.get(dut.map2[i]) for i in range(2 * T.N_L2)],
                       map3=[ctx.get(dut.map3[i]) for i in range(2 * T.N_L3)],
                       cnt2=[ctx.get(dut.cnt2[i]) for i in range(2)],
                       cnt3=[ctx.get(dut.cnt3[i]) for i in range(2)],
                       counts=[ctx.get(dut.n_count), ctx.get(dut.t_count), ctx.get(dut.c_count)],
                       connected=sorted(connected))
            want = dict(n_live=list(S.n_live), t_live=list(S.t_live), l5_conn=list(S.l5_conn),
                        map2=list(S.map2.reshape(-1)), map3=list(S.map3.reshape(-1)),
                        cnt2=list(S.cnt2), cnt3=list(S.cnt3),
                        counts=[int(S.n_live.sum()), int(S.t_live.sum()), int(S.l5_conn.sum())],
                        connected=[int(j) for j in np.flatnonzero(S.l5_conn != before)])
            for k in got:
                if [int(v) for v in got[k]] != [int(v) for v in want[k]]:
                    bad.append((tick, k, got[k], want[k]))
            if tick % 10 and tick != 149:
                continue
            # the memories: n_in of every live neuron through its slot word and t_slot
            for name in ("t_slot", "t_slot_of", "c_slot", "c_terminal_slot",
                         "connection_slot_of", "n_slot_of"):
                words[name] = memory(name)
            banks = {k: [memory(f"{k}_{b}") for b in range(P)] for k in ("nw", "ti")}

            def slot_word(kind, s):
                return banks[kind][s % P][s // P]
            n_count, t_count, c_count = got["counts"]
            w = common.TID.width
            n_in = np.full((T.N_NEURONS, 2), -1, np.int64)
            for s in range(n_count):
                word = slot_word("nw", s)
                n = word >> 2 * w
                for i, ts in enumerate(bits(word & ((1 << 2 * w) - 1), 2, w, signed=True)):
                    n_in[n, i] = words["t_slot"][ts] if ts >= 0 else -1
                if words["n_slot_of"][n] != s and n not in ctl.FIXED_NEURONS:
                    bad.append((tick, "n_slot_of", n, s))
            live = S.n_live != 0
            if not np.array_equal(n_in[live], S.n_in[live]):
                bad.append((tick, "n_in", np.flatnonzero((n_in != S.n_in).any(1) & live)))
            for s in range(t_count):
                k = words["t_slot"][s]
                if words["t_slot_of"][k] != s or slot_word("ti", s) != ctl.term_info(k):
                    bad.append((tick, "terminal slot", s, k))
            conns = [words["c_slot"][c] for c in range(c_count)]
            if sorted(conns) != [int(j) for j in np.flatnonzero(S.l5_conn)]:
                bad.append((tick, "c_slot", conns))
            for c, j in enumerate(conns):
                if (words["connection_slot_of"][j] != c or words["c_terminal_slot"][c]
                        != words["t_slot_of"][T.T_L5 + j]):
                    bad.append((tick, "connection", c, j))
        assert S.cnt3.sum() > 4 and S.l5_conn.sum() > 2, (S.cnt3, S.l5_conn.sum())
    run(m, bench, clocked=True)
    assert not bad, bad[:5]


# ---- Sequencer ----------------------------------------------------------------------------------

@pytest.mark.parametrize("lanes", (1, 2, 4, 8))
def test_sequencer_schedule(lanes):
    """The INIT sweep takes `schedule.init_cycles(P)` cycles; then for random live counts each
    tick's ``done`` comes `schedule.cycles_per_tick` cycles after the request, each pass issues
    ceil(items / P) groups (0, 1, 2, ... in order), CTRL0-6 come one a cycle, CONTROL_START
    cycles after the last neuron group; a request while busy sets ``overrun``; the frame is
    latched clamped; ``clock`` counts the ticks."""
    fx = fixed("default")
    P = lanes
    dut = Sequencer(fixed=fx, lanes=P, clock_bits=8)
    rng = random.Random(SEED)
    bad = []

    async def bench(ctx):
        n = 0
        while ctx.get(dut.init):
            n += 1
            await ctx.tick()
        if n != schedule.init_cycles(P) or not ctx.get(dut.idle):
            bad.append(("init", n))
        for tick in range(40):
            counts = (rng.randrange(1, T.N_NEURONS + 1), rng.randrange(1, T.N_TERMINALS + 1),
                      rng.choice((0, 0, rng.randrange(T.N_L4 + 1))))
            for port, v in zip((dut.n_count, dut.t_count, dut.c_count), counts):
                ctx.set(port, v)
            frame = [rng.randrange(2048) for _ in range(3)]
            for port, v in zip((dut.d_left, dut.d_front, dut.d_right), frame):
                ctx.set(port, v)
            ctx.set(dut.tick, 1)
            await ctx.tick()
            ctx.set(dut.tick, 0)
            cycles, issued, ctrl_at = 1, {"l5": [], "n": [], "t": []}, []
            last_n = None
            while not ctx.get(dut.done):
                if tick == 7 and cycles == 3:
                    ctx.set(dut.tick, 1)            # a request while busy
                for k, port in (("l5", dut.l5_issue), ("n", dut.n_issue), ("t", dut.t_issue)):
                    if ctx.get(port):
                        issued[k].append(ctx.get(dut.group))
                        if k == "n":
                            last_n = cycles
                if ctx.get(dut.ctrl):
                    ctrl_at.append((cycles, ctx.get(dut.ctrl)))
                await ctx.tick()
                ctx.set(dut.tick, 0)
                cycles += 1
            n_n, n_t, n_l5 = counts
            want = schedule.cycles_per_tick(n_n, n_t, n_l5, lanes=P)
            groups = {"l5": -(-3 * n_l5 // P), "n": -(-n_n // P), "t": -(-n_t // P)}
            got_frame = [ctx.get(p) for p in (dut.frame_d_left, dut.frame_d_front,
                                              dut.frame_d_right)]
            if (cycles != want or any(issued[k] != list(range(groups[k])) for k in groups)
                    or ctrl_at != [(last_n + schedule.CONTROL_START + k, 1 << k)
                                   for k in range(schedule.CONTROL_CYCLES)]
                    or got_frame != [min(d, fx.d_max_mm) for d in frame]
                    or ctx.get(dut.clock) != tick + 1
                    or ctx.get(dut.overrun) != (tick >= 7)):
                bad.append((tick, counts, cycles, want, {k: len(v) for k, v in issued.items()},
                            groups, ctrl_at[:1], got_frame))
    run(dut, bench, clocked=True)
    assert not bad, bad[:5]


# ---- Episode, with the other control steps ------------------------------------------------------

# short epochs (and hold, relearning) so that episodes start, end, are interrupted, complete and
# are relearned within a few thousand ticks; every variant the RTL implements on, or none
CONTROL_CONFIGS = {
    "variants": replace(CONFIGS["variants_boundary"], learning=replace(
        CONFIGS["variants_boundary"].learning, epoch_ms=40, start_hold_ms=8,
        relearn_after_ms=30)),
    "paper": CONFIGS["learning_stress"],
}


class _ControlHarness:
    """The control steps as the controller wires them: `Episode` with `TD`, `Reward`,
    `TurnRegime`, `Growth`, `Motor` and the `Memories`; the frame, the active neurons and the
    spikes are inputs."""

    def __init__(self, fx, lanes, orders):
        td = ctl.td_ranges(fx)
        geo, mems = _memories(fx, td, lanes)
        self.mems = mems
        m = self.m = Module()
        d_bits = len(Const(fx.d_max_mm))
        self.frame = [Signal(d_bits, name=f"d{i}") for i in range(3)]
        self.sonar, self.follow, self.vetoed = Signal(4), Signal(), Signal()
        self.active = Signal(data.ArrayLayout(common.NID, T.N_CLUSTERS))
        self.spk, self.spk_out = Signal(T.N_NEURONS), Signal(T.N_NEURONS)
        self.ctrl, self.start = Signal(schedule.CONTROL_CYCLES), Signal()
        hold = ctl.has_hold(fx)
        m.submodules.memories = mems
        self.regime = regime = TurnRegime(fixed=fx)
        self.reward = reward = Reward(fixed=fx, td=td)
        self.growth = growth = Growth(
            geometry=geo, n_live=np.asarray(ctl._INITIAL.n_live),
            t_live=np.asarray(ctl._INITIAL.t_live), t_fixed=ctl.FIXED_TERMINALS,
            term_infos=[ctl.term_info(k) for k in range(T.N_TERMINALS)])
        self.td = tdb = TD(fixed=fx, td=td, geometry=geo)
        self.episode = episode = Episode(fixed=fx, orders=orders, hold=hold, geometry=geo)
        self.motor = motor = Motor(fixed=fx)
        for name, b in (("regime", regime), ("reward", reward), ("growth", growth), ("td", tdb),
                        ("episode", episode), ("motor", motor)):
            m.submodules[name] = b
        for name, client in (("growth", growth), ("td", tdb), ("episode", episode)):
            join(m, client.mem, getattr(mems, name))
        wire_control_steps(m, fx, regime=regime, reward=reward, growth=growth, td=tdb,
                           episode=episode, motor=motor, frame=self.frame, sonar=self.sonar,
                           follow=self.follow, vetoed=self.vetoed, active=self.active,
                           spk=self.spk,
                           spk_out=self.spk_out, ctrl=self.ctrl, start=self.start)


@pytest.mark.parametrize("name,lanes", [("variants", 1), ("paper", 4), ("variants", 2)])
def test_control_steps_random_ticks(name, lanes, TICKS=3000):
    """Situations (active neurons, frame) held for random stretches, random spikes; per tick
    CTRL0-6, against the kernel's order of `selforg.grow`, `learning.step` (with the golden TD
    arithmetic), `selforg.connect_layer5` and `motor.step`: S.ep, epoch, cut, complete, H and
    S.motor after every tick, ASE, r_prev and v_prev in the memories every 100 ticks; one tick in
    100 vetoed. The stream must have started, ended, interrupted, vetoed and completed episodes
    (and relearned one, with the variants)."""
    fx = derive(CONTROL_CONFIGS[name])
    C = golden_constants(fx)
    S = initial_state(np.int64, ONE, 0, away_first=bool(fx.away_first))
    H = new_hold(fx)
    h = _ControlHarness(fx, lanes, list(S.order))
    ep, mot = h.episode, h.motor
    rng = np.random.default_rng(SEED)
    P = lanes
    bad = []
    seen = dict(starts=0, ends=0, interrupts=0, completes=0, relearns=0, vetoes=0)
    td_fns = (golden.td.epoch, golden.td.start, golden.td.forward_cut, golden.td.turn_cut)

    epoch_bits = len(Const(fx.epochs))

    def fields(v, n, width):
        return [(v >> (width * i)) & ((1 << width) - 1) for i in range(n)]

    def bits(v, n):
        return fields(v, n, 1)

    async def bench(ctx):
        left = 0
        for tick in range(TICKS):
            if left == 0:            # a new situation
                left = int(rng.integers(20, 500))
                actives = _random_actives(rng, S)
                frame = np.array([int(rng.integers(fx.d_max_mm + 1)) for _ in range(3)]
                                 + [int(rng.integers(16)), int(rng.integers(2))], np.int64)
                if rng.random() < 0.3:
                    frame[1] = int(rng.integers(fx.forward_stop_mm + 1))
                done = np.flatnonzero(S.complete)
                if done.size and rng.random() < 0.5:
                    # a completed neuron the follow side's winner, to be relearned
                    j = int(done[rng.integers(done.size)])
                    actives[T.C_L4[j // T.N_L3]] = T.L4_BASE[0] + j
                    actives[T.C_L4[1 - j // T.N_L3]] = -1
                    frame[4] = j // T.N_L3
            left -= 1
            if rng.random() < 0.005:        # a change of the active neurons alone
                actives = _random_actives(rng, S)
            S.active[:] = actives
            spk = (rng.random(T.N_NEURONS) < 0.15).astype(np.int64) * S.n_live
            spk_out = spk.copy()
            activity.gate_layer4.py_func(spk_out, S.active, spk)
            S.spk_out[:] = spk_out
            vetoed = int(rng.random() < 0.01)
            was = (int(S.ep[0]), S.complete.copy(), S.epoch.copy())
            selforg.grow.py_func(S)
            regime = receptors.turn_regime(frame, C)
            learning.step.py_func(S, H, C, frame, int(frame[3]), int(frame[4]), regime, vetoed,
                                  *td_fns)
            selforg.connect_layer5.py_func(S, fx.ase_init)
            cmd = motor.step.py_func(S, H, spk, C)
            seen["vetoes"] += int(was[0] and vetoed)
            seen["starts"] += int(not was[0] and S.ep[0])
            seen["ends"] += int(was[0] and not S.ep[0])
            seen["completes"] += int((S.complete > was[1]).sum())
            seen["relearns"] += int((S.complete < was[1]).sum())
            seen["interrupts"] += int(was[0] and not S.ep[0]
                                      and (S.epoch < fx.epochs).all(axis=1)[was[0] and
                                                                             int(S.ep[1])])
            # the RTL tick
            for i, port in enumerate(h.frame):
                ctx.set(port, int(frame[i]))
            ctx.set(h.sonar, int(frame[3]))
            ctx.set(h.follow, int(frame[4]))
            ctx.set(h.vetoed, vetoed)
            for c in range(T.N_CLUSTERS):
                ctx.set(h.active[c], int(S.active[c]))
            ctx.set(h.spk, sum(int(v) << n for n, v in enumerate(spk)))
            ctx.set(h.spk_out, sum(int(v) << n for n, v in enumerate(spk_out)))
            ctx.set(h.start, 1)
            await ctx.tick()
            ctx.set(h.start, 0)
            for k in range(schedule.CONTROL_CYCLES):
                ctx.set(h.ctrl, 1 << k)
                await ctx.tick()
            ctx.set(h.ctrl, 0)
            got = dict(
                ep=[ctx.get(ep.ep_run), ctx.get(ep.ep_j), ctx.get(ep.ep_m), ctx.get(ep.ep_t),
                    ctx.get(ep.ep_chg)] + [ctx.get(ep.ep_l1[i]) for i in range(4)],
                epoch=fields(ctx.get(ep.epoch.as_value()), 3 * T.N_L4, epoch_bits),
                cut=bits(ctx.get(ep.cut.as_value()), 3 * T.N_L4),
                complete=bits(ctx.get(ep.complete), T.N_L4),
                motor=[ctx.get(mot.motor_latch), ctx.get(mot.motor_win),
                       ctx.get(mot.motor_fired), ctx.get(mot.motor)])
            want = dict(ep=list(S.ep), epoch=list(S.epoch.reshape(-1)),
                        cut=list(S.cut.reshape(-1)), complete=list(S.complete),
                        motor=list(S.motor) + [int(cmd)])
            if ctl.has_hold(fx):
                got["hold"] = [ctx.get(ep.hold_winner[0]), ctx.get(ep.hold_winner[1])] + [
                    ctx.get(ep.hold_ticks[i]) if fx.start_hold_ticks else 0
                    for i in range(2)] + [ctx.get(ep.hold_regime) - 1] + [
                    ctx.get(ep.hold_out) if fx.relearn_ticks else 0,
                    ctx.get(ep.hold_value) if fx.turn_from_start else 0]
                want["hold"] = list(H[:7])
            for k in got:
                if [int(v) for v in got[k]] != [int(v) for v in want[k]]:
                    bad.append((tick, k, got[k], want[k]))
            if bad:
                break
            if tick % 100 == 99:
                mm = h.mems.elaborated
                words = [[ctx.get(mm[f"ase_{b}"].data[a]) for a in range(mm["ase_0"].depth)]
                         for b in range(P)]
                slot_of = [ctx.get(mm["connection_slot_of"].data[j]) for j in range(T.N_L4)]
                for j in np.flatnonzero(S.l5_conn):
                    items = [3 * slot_of[j] + k for k in range(3)]
                    got_ase = [words[i % P][i // P] for i in items]
                    if got_ase != [int(v) for v in S.ase[j]]:
                        bad.append((tick, "ase", int(j), got_ase, list(S.ase[j])))
                for name, arr, bits_ in (("r_prev", S.r_prev, ctl.td_ranges(fx).r_bits),
                                         ("v_prev", S.v_prev, ctl.td_ranges(fx).v_bits)):
                    for j in range(T.N_L4):
                        word = ctx.get(mm[name].data[j])
                        vals = [(word >> (bits_ * k)) & ((1 << bits_) - 1) for k in range(3)]
                        vals = [v - (1 << bits_) if name == "v_prev" and v >> (bits_ - 1) else v
                                for v in vals]
                        started = S.epoch[j] > 0
                        if [v for v, s in zip(vals, started) if s] != [
                                int(v) for v, s in zip(arr[j], started) if s]:
                            bad.append((tick, name, j, vals, list(arr[j])))
    run(h.m, bench, clocked=True)
    assert not bad, bad[:5]
    need = ["starts", "ends", "completes", "vetoes"] + (["relearns"] if fx.relearn_ticks else [])
    assert all(seen[k] for k in need), seen


# ---- the passes ---------------------------------------------------------------------------------

def _issue(ctx, dut, items, lanes, drain):
    """Issue the groups of a pass over ``items`` slots (as the sequencer does), then drain."""
    async def go():
        for g in range(-(-items // lanes)):
            ctx.set(dut.issue, 1)
            ctx.set(dut.group, g)
            await ctx.tick()
        ctx.set(dut.issue, 0)
        for _ in range(drain):
            await ctx.tick()
    return go()


def _grown(rng, S):
    """A random grown network's live neurons and terminals: each grown item live with
    probability 1/2 (the neuron inputs and slots need not be reachable by growth here)."""
    n_live = np.asarray(ctl._INITIAL.n_live).copy()
    t_live = np.asarray(ctl._INITIAL.t_live).copy()
    n_live[rng.random(T.N_NEURONS) < 0.5] = 1
    t_live[rng.random(T.N_TERMINALS) < 0.5] = 1
    return n_live, t_live


def _slots(fixed_items, live):
    """Slot order: the fixed items, then the other live ones in index order."""
    return list(fixed_items) + [k for k in range(len(live)) if live[k] and k not in fixed_items]


def _put(ctx, mems, kind, slot, value, lanes):
    """Write slot ``slot`` of banked memory ``kind`` (bank slot % P, address slot // P)."""
    ctx.set(mems.elaborated[f"{kind}_{slot % lanes}"].data[slot // lanes], int(value))


def _get(ctx, mems, kind, slot, lanes):
    return ctx.get(mems.elaborated[f"{kind}_{slot % lanes}"].data[slot // lanes])


@pytest.mark.parametrize("lanes", (1, 4))
def test_terminal_pass_random_states(lanes):
    """Random terminal states (x, y, U1 within their invariant) in the slots of a random grown
    network, random receptor and last-tick gated spikes: one pass against
    `golden.synapse.step` of every live terminal; every y copy written with its bank."""
    fx = fixed("default")
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    dut = TerminalPass(fixed=fx, geometry=geo, group_shape=group_shape(lanes))
    m = Module()
    m.submodules.memories, m.submodules.terminals = mems, dut
    join(m, dut.mem, mems.terminal)
    K = GoldenController().class_table
    tb = T.static_tables()
    rng = np.random.default_rng(SEED)
    bad = []

    async def bench(ctx):
        for trial in range(4):
            _, t_live = _grown(rng, None)
            slots = _slots(ctl.FIXED_TERMINALS, t_live)
            state = {}
            for s, k in enumerate(slots):
                x = int(rng.integers(ONE + 1))
                y = int(rng.integers(min(ONE - x, ONE - 1) + 1))
                u = int(rng.integers(ONE))
                state[k] = (x, y, u)
                for kind, v in (("tx", x), ("ty", y), ("tu", u), ("ti", ctl.term_info(k))):
                    _put(ctx, mems, kind, s, v, lanes)
            rsp = rng.integers(0, 2, len(T.RECEPTORS))
            spk_out = rng.integers(0, 2, T.N_NEURONS)
            ctx.set(dut.spk_out, sum(int(v) << n for n, v in enumerate(spk_out)))
            ctx.set(dut.receptor_spikes, sum(int(v) << r for r, v in enumerate(rsp)))
            ctx.set(dut.terminals, len(slots))
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            ctx.set(dut.spk_out, 0)              # the pass reads the copy latched at the start
            await _issue(ctx, dut, len(slots), lanes, schedule.TERMINAL_DRAIN + 1)
            for s, k in enumerate(slots):
                src = int(tb["t_src"][k])
                sp = int(rsp[-1 - src]) if src < 0 else int(spk_out[src])
                want = tuple(int(v) for v in golden.synapse.step(*state[k], sp,
                                                                 int(tb["t_cls"][k]), K))
                got = tuple(_get(ctx, mems, kind, s, lanes) for kind in ("tx", "ty", "tu"))
                if got != want:
                    bad.append((trial, s, k, got, want))
                copies = {_get(ctx, mems, f"y{r}", s, lanes) for r in range(2 * lanes)}
                if copies != {want[1]}:
                    bad.append((trial, s, "y copies", copies))
    run(m, bench, clocked=True)
    assert not bad, bad[:5]


@pytest.mark.parametrize("name,lanes", [("default", 1), ("default", 4), ("variants", 2)])
def test_neuron_pass_random_states(name, lanes):
    """Random membranes, refractory counts, traces and y of a random grown network (the slot
    words' inputs random live terminals of the right kind), random layer-5 sums: one pass
    against the kernel's input currents, `golden.neuron.step` and `activity.update_trace`; the
    raw spikes and the activity candidates (in slot order) too."""
    fx = fixed(name)
    C = golden_constants(fx)
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    dut = NeuronPass(fixed=fx, geometry=geo, group_shape=group_shape(lanes),
                     tables=T.static_tables())
    m = Module()
    m.submodules.memories, m.submodules.neurons = mems, dut
    join(m, dut.mem, mems.neuron)
    gc = GoldenController(params=CONFIGS[name])
    K = gc.class_table
    tb = T.static_tables()
    rng = np.random.default_rng(SEED)
    bad = []
    cands = []

    async def bench(ctx):
        for trial in range(4):
            n_live, t_live = _grown(rng, None)
            slots = _slots(ctl.FIXED_NEURONS, n_live)
            t_slots = _slots(ctl.FIXED_TERMINALS, t_live)
            # y mostly small (a large one fires any neuron, whatever else its input)
            ty = {k: int(rng.integers(ONE >> int(rng.choice((0, 8, 12, 14))))) for k in t_slots}
            for s, k in enumerate(t_slots):
                for r in range(2 * lanes):
                    _put(ctx, mems, f"y{r}", s, ty[k], lanes)
            current = [int(rng.integers(1 << 20)) for _ in range(3)]
            for k in range(3):
                ctx.set(dut.current[k], current[k])
            want, nv, nref, act = {}, {}, np.zeros(T.N_NEURONS, np.int64), {}
            for s, n in enumerate(slots):
                ins = [int(v) for v in tb["n_in"][n]]
                if n not in ctl.FIXED_NEURONS:  # random live terminals (the second none for some)
                    ins = [int(t_slots[0] if rng.random() < 0.2 else rng.choice(t_slots))
                           for _ in range(2)]           # (slot 0 often: a slot, not none)
                    if n < T.L4_BASE[0] and rng.random() < 0.3:
                        ins[1] = -1
                slot_of = {k: i for i, k in enumerate(t_slots)}
                word = ctl.slot_word(slot_of[ins[0]] if ins[0] >= 0 else -1,
                                     slot_of[ins[1]] if ins[1] >= 0 else -1, n)
                # mostly below the threshold (1.0: UQ7.30) and not refractory: the input decides
                nv[n] = int(rng.integers(1 << int(rng.choice((36, 30, 27, 20)))))
                nref[n] = int(rng.integers(fx.refractory + 1)) if rng.random() < 0.3 else 0
                act[n] = int(rng.integers(fx.act_max + 1))
                for kind, v in (("nw", word), ("nv", nv[n]), ("nref", nref[n]),
                                ("act", act[n])):
                    _put(ctx, mems, kind, s, v, lanes)
                c = int(tb["n_cls"][n])
                if n >= T.L5_BASE:
                    current_in = current[n - T.L5_BASE]
                elif n >= T.L4_BASE[0]:
                    current_in = (golden.neuron.input_from_y(ty[ins[0]], c, K, C)
                                  + golden.neuron.input_from_gate(ty[ins[1]], C))
                else:
                    current_in = golden.neuron.input_from_y(ty[ins[0]], c, K, C)
                    if ins[1] >= 0:
                        current_in += golden.neuron.input_from_y(ty[ins[1]], c, K, C)
                v, fired = golden.neuron.step(nv[n], nref, n, current_in, c, K, C)
                a = np.array([act[n]], np.int64)
                activity.update_trace.py_func(a, 0, fired, C)
                want[n] = (int(v), int(nref[n]), int(a[0]), int(fired))
            ctx.set(dut.neurons, len(slots))
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            cands.clear()
            for g in range(-(-len(slots) // lanes) + schedule.NEURON_DRAIN + 1):
                ctx.set(dut.issue, g < -(-len(slots) // lanes))
                ctx.set(dut.group, g)
                await ctx.tick()
                for c in dut.candidates:
                    if ctx.get(c.valid):
                        cands.append((ctx.get(c.neuron), ctx.get(c.trace), ctx.get(c.cluster)))
            spk = ctx.get(dut.spk)
            for s, n in enumerate(slots):
                got = (_get(ctx, mems, "nv", s, lanes), _get(ctx, mems, "nref", s, lanes),
                       _get(ctx, mems, "act", s, lanes), (spk >> n) & 1)
                if got != want[n]:
                    bad.append((trial, s, n, got, want[n]))
            in_cluster = [n for n in slots if tb["n_cluster"][n] >= 0]
            if cands != [(n, want[n][2], int(tb["n_cluster"][n])) for n in in_cluster]:
                bad.append((trial, "candidates", cands[:4]))
            if spk >> T.N_NEURONS or any((spk >> n) & 1 for n in range(T.N_NEURONS)
                                         if not n_live[n]):
                bad.append((trial, "spk", spk))
    run(m, bench, clocked=True)
    assert not bad, bad[:5]


@pytest.mark.parametrize("lanes", (1, 2, 4))
def test_l5_pass_random_connections(lanes):
    """Random layer-5 connections (in a random connection-slot order), ASE words, y of their
    terminals and episode states: one pass against the kernel's sum of `input_l5` over the
    connections `learning.transmit_mask` lets through."""
    fx = fixed("default")
    C = golden_constants(fx)
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    dut = L5Pass(fixed=fx, geometry=geo, group_shape=group_shape(lanes),
                 base_shape=base_shape(lanes))
    m = Module()
    m.submodules.memories, m.submodules.l5 = mems, dut
    join(m, dut.mem, mems.l5)
    rng = np.random.default_rng(SEED)
    bad = []

    async def bench(ctx):
        for trial in range(8):
            S = initial_state(np.int64, ONE, 0, away_first=bool(fx.away_first))
            conn = [int(j) for j in rng.permutation(T.N_L4)[:int(rng.integers(1, T.N_L4 + 1))]]
            S.l5_conn[conn] = 1
            S.cut[:] = rng.random((T.N_L4, 3)) < 0.3
            S.complete[:] = rng.random(T.N_L4) < 0.4
            S.ep[0], S.ep[1], S.ep[2] = rng.random() < 0.7, rng.choice(conn), rng.integers(3)
            # connection slot c: j, and its terminal's slot (all different)
            t_slot = dict(zip(conn, (int(s) for s in rng.permutation(T.N_TERMINALS))))
            for c, j in enumerate(conn):
                ctx.set(mems.elaborated["c_slot"].data[c], j)
                ctx.set(mems.elaborated["c_terminal_slot"].data[c], t_slot[j])
            ty = {j: int(rng.integers(ONE)) for j in conn}
            for j in conn:
                for r in range(2 * lanes):
                    _put(ctx, mems, f"y{r}", t_slot[j], ty[j], lanes)
            for c, j in enumerate(conn):
                for k in range(3):
                    S.ase[j, k] = int(rng.integers(fx.ase_max + 1))
                    _put(ctx, mems, "ase", 3 * c + k, S.ase[j, k], lanes)
            mask = np.zeros((T.N_L4, 3), np.bool_)
            learning.transmit_mask.py_func(S, mask)
            want = [sum(int(golden.neuron.input_l5(ty[j], int(S.ase[j, k]), C))
                        for j in conn if mask[j, k]) for k in range(3)]
            for port, v in ((dut.cut, S.cut), (dut.complete, S.complete)):
                ctx.set(port.as_value() if hasattr(port, "as_value") else port,
                        sum(int(b) << i for i, b in enumerate(np.asarray(v).reshape(-1))))
            ctx.set(dut.ep_run, int(S.ep[0]))
            ctx.set(dut.ep_j, int(S.ep[1]))
            ctx.set(dut.ep_m, int(S.ep[2]))
            ctx.set(dut.connections, len(conn))
            ctx.set(dut.start, 1)
            await ctx.tick()
            ctx.set(dut.start, 0)
            base, move = 0, 0
            for g in range(-(-3 * len(conn) // lanes)):    # the sequencer's item stepping
                ctx.set(dut.issue, 1)
                ctx.set(dut.group, g)
                ctx.set(dut.base, base)
                ctx.set(dut.move, move)
                await ctx.tick()
                base, move = base + (move + lanes) // 3, (move + lanes) % 3
            ctx.set(dut.issue, 0)
            for _ in range(schedule.L5_DRAIN + 1):
                await ctx.tick()
            got = [ctx.get(dut.current[k]) for k in range(3)]
            if got != want:
                bad.append((trial, len(conn), got, want))
    run(m, bench, clocked=True)
    assert not bad, bad[:5]


# ---- Memories -----------------------------------------------------------------------------------

@pytest.mark.parametrize("lanes", (1, 4))
def test_memories_init_and_order(lanes):
    """After the INIT sweep (`schedule.init_cycles(P)` cycles of ``init``) every memory but the
    slot maps holds its initial contents, whatever was in it; of two clients addressing one
    port in a cycle the later of `READERS` / `WRITERS` is served, and the sweep over all."""
    fx = fixed("default")
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    rng = np.random.default_rng(SEED)
    bad = []
    ase = flipped(mems.td), flipped(mems.episode), flipped(mems.readback), flipped(mems.l5)

    async def bench(ctx):
        mm = mems.elaborated
        init = {name: [int(v) for v in mem.init] + [0] * (mem.depth - len(mem.init))
                for name, mem in mm.items()}
        for name, mem in mm.items():           # garbage everywhere
            for a in range(mem.depth):
                ctx.set(mem.data[a], int(rng.integers(1 << min(Shape.cast(mem.shape).width, 62))))
        maps = {name: [ctx.get(mm[name].data[a]) for a in range(mm[name].depth)]
                for name in ("t_slot", "c_slot")}
        for a in range(schedule.init_cycles(lanes)):
            ctx.set(mems.init, 1)
            ctx.set(mems.init_addr, a)
            await ctx.tick()
        ctx.set(mems.init, 0)
        for name, mem in mm.items():
            got = [ctx.get(mem.data[a]) for a in range(mem.depth)]
            want = maps[name] if name in maps else (
                None if name in ("t_slot_of", "n_slot_of", "c_terminal_slot",
                                 "connection_slot_of") else init[name])
            if want is not None and got != want:
                bad.append((name, got[:4], want[:4]))
        # two writers of ase bank 0 in one cycle (TD, relearning): relearning's; the sweep's
        td_w, ep_w = ase[0].ase_wr[0], ase[1].ase_wr[0]
        for req, addr, value in ((td_w, 1, 111), (ep_w, 2, 222)):
            ctx.set(req.en, 1)
            ctx.set(req.addr, addr)
            ctx.set(req.data, value)
        await ctx.tick()
        words = [ctx.get(mm["ase_0"].data[a]) for a in (1, 2)]
        if words != [init["ase_0"][1], 222]:
            bad.append(("ase write order", words))
        ctx.set(mems.init, 1)
        ctx.set(mems.init_addr, 1)
        await ctx.tick()
        ctx.set(mems.init, 0)
        for req in (td_w, ep_w):
            ctx.set(req.en, 0)
        if ctx.get(mm["ase_0"].data[1]) != init["ase_0"][1]:
            bad.append(("init write order",))
        # three readers of ase bank 0 (l5, td, readback): the readback's address is served
        ctx.set(mm["ase_0"].data[3], 333)
        ctx.set(mm["ase_0"].data[4], 444)
        ctx.set(mm["ase_0"].data[5], 555)
        for req, addr in ((ase[3].ase_rd[0], 3), (ase[0].ase_rd[0], 4), (ase[2].ase_rd[0], 5)):
            ctx.set(req.en, 1)
            ctx.set(req.addr, addr)
        await ctx.tick()
        got = [ctx.get(r.ase_rd[0].data) for r in (ase[3], ase[0], ase[2])]
        if got != [555] * 3:
            bad.append(("ase read order", got))
    run(mems, bench, clocked=True)
    assert not bad, bad[:5]


# ---- Readback -----------------------------------------------------------------------------------

@pytest.mark.parametrize("name,lanes", [("default", 1), ("variants", 4)])
def test_readback_every_region(name, lanes):
    """A partly grown golden state after a random run, put into the registers (the block's
    inputs) and the memories in the controller's slot layout
    (`hdl.lane_efficiency.grown_layout`): every address of every region reads what
    `hdl.verilated.probe.golden_state` has there, two cycles after its address."""
    from hdl.lane_efficiency import grown_layout
    from hdl.verilated.probe import FIELDS, STATIC, golden_state
    fx = fixed(name)
    td = ctl.td_ranges(fx)
    geo, mems = _memories(fx, td, lanes)
    g = GoldenController(params=CONFIGS[name], seed=0)
    rng = random.Random(SEED)
    for _ in range(40):                     # grown and learned a little
        mm = [rng.randrange(300, 2000) for _ in range(3)]
        g.run(SensorFrame(*(d / 1000 for d in mm), rng.randrange(16), rng.randrange(2)), 250)
    S, H = g.state, g.hold
    want = golden_state(g)
    hold = ctl.has_hold(fx)
    hold_fields = ("winner", "regime") + (("ticks",) if fx.start_hold_ticks else ()) + (
        ("out",) if fx.relearn_ticks else ()) + (("value",) if fx.turn_from_start else ())
    probe_ctl = ctl.Controller(fixed=fx, seed=0, lanes=lanes)
    # the registers' shapes, from the blocks that hold them (as the controller wires them)
    growth = Growth(geometry=geo, n_live=np.asarray(ctl._INITIAL.n_live),
                    t_live=np.asarray(ctl._INITIAL.t_live), t_fixed=ctl.FIXED_TERMINALS,
                    term_infos=[0] * T.N_TERMINALS)
    episode = Episode(fixed=fx, orders=probe_ctl.orders, hold=hold, geometry=geo)
    owners = {"phase": ReceptorBank(fixed=fx), "clock": Sequencer(fixed=fx, lanes=lanes,
                                                                  clock_bits=32),
              "spk_out": Activity(fixed=fx, lanes=lanes, fixed_neurons=ctl.FIXED_NEURONS),
              "active": None, "motor_latch": Motor(fixed=fx)}
    owners["active"] = owners["spk_out"]
    shapes = {k: getattr(owners[k], k).shape() for k in ("phase", "clock", "spk_out", "active")}
    shapes.update({k: getattr(growth, k).shape() for k in (
        "t_live", "n_live", "map2", "map3", "cnt2", "cnt3", "l5_conn")})
    shapes.update({k: getattr(episode, k).shape() for k in (
        "complete", "epoch", "cut", "ep_run", "ep_j", "ep_m", "ep_t", "ep_chg", "ep_l1")})
    shapes.update({k: getattr(owners["motor_latch"], k).shape() for k in (
        "motor_latch", "motor_win", "motor_fired")})
    shapes.update({f"hold_{k}": getattr(episode, f"hold_{k}").shape() for k in hold_fields
                   if hold})
    dut = Readback(fixed=fx, geometry=geo, regions=ctl.REGION, index_bits=ctl.INDEX_BITS,
                   region_bits=ctl.REGION_BITS, width=probe_ctl.rb_width, td=td,
                   tables=T.static_tables(), orders=probe_ctl.orders,
                   hold=hold_fields if hold else (), ep_fields=len(ctl.EP_FIELDS), shapes=shapes)
    m = Module()
    m.submodules.memories, m.submodules.readback = mems, dut
    join(m, dut.mem, mems.readback)
    lay = grown_layout(S, lanes)
    P = lanes
    bad = []

    def flat(v):
        return [int(x) for x in np.asarray(v).reshape(-1)]

    async def bench(ctx):
        mm = mems.elaborated
        # the memories in the slot layout
        for s, k in enumerate(lay["t_slots"]):
            for kind, v in (("tx", S.tx[k]), ("ty", S.ty[k]), ("tu", S.tu[k])):
                _put(ctx, mems, kind, s, v, P)
            ctx.set(mm["t_slot"].data[s], k)
            ctx.set(mm["t_slot_of"].data[k], s)
        for s, n in enumerate(lay["n_slots"]):
            for kind, v in (("nv", S.nv[n]), ("nref", S.nref[n]), ("act", S.act[n]),
                            ("nw", lay["words"][s])):
                _put(ctx, mems, kind, s, v, P)
            ctx.set(mm["n_slot_of"].data[n], s)
        for c, j in enumerate(lay["c_slots"]):
            ctx.set(mm["connection_slot_of"].data[j], c)
            for k in range(3):
                _put(ctx, mems, "ase", 3 * c + k, S.ase[j, k], P)
        for name, arr, bits_ in (("r_prev", S.r_prev, td.r_bits), ("v_prev", S.v_prev, td.v_bits)):
            for j in range(T.N_L4):
                ctx.set(mm[name].data[j], sum((int(v) & ((1 << bits_) - 1)) << (bits_ * k)
                                              for k, v in enumerate(arr[j])))
        # the registers
        regs = {"phase": S.rec_phase, "clock": S.clock, "t_live": S.t_live,
                "n_live": S.n_live, "spk_out": S.spk_out, "active": S.active, "map2": S.map2,
                "map3": S.map3, "cnt2": S.cnt2, "cnt3": S.cnt3, "l5_conn": S.l5_conn,
                "complete": S.complete, "epoch": S.epoch, "cut": S.cut, "ep_run": S.ep[0],
                "ep_j": S.ep[1], "ep_m": S.ep[2], "ep_t": S.ep[3], "ep_chg": S.ep[4],
                "ep_l1": S.ep[5:9], "motor_latch": S.motor[0], "motor_win": S.motor[1],
                "motor_fired": S.motor[2]}
        if hold:
            regs.update(hold_winner=H[0:2], hold_regime=H[4] + 1, hold_ticks=H[2:4],
                        hold_out=H[5], hold_value=H[6])
        for k, v in regs.items():
            if k not in shapes:
                continue
            port = getattr(dut, k)
            port = port.as_value() if isinstance(port, data.View) else port
            values = flat(v)
            width = len(port) // len(values)
            ctx.set(port, sum((x & ((1 << width) - 1)) << (width * i)
                              for i, x in enumerate(values)))
        ctx.set(dut.idle, 1)
        names = FIELDS + STATIC + (("hold",) if hold else ())
        addrs = [(r, (r.number << ctl.INDEX_BITS) | (row * r.stride + col))
                 for r in ctl.REGIONS if r.name in names
                 for row in range(r.depth // r.stride) for col in range(r.columns)]
        got = {r.name: [] for r, _ in addrs}
        w = probe_ctl.rb_width
        for i in range(len(addrs) + ctl.RB_LATENCY):
            if i < len(addrs):
                ctx.set(dut.rb_addr, addrs[i][1])
            await ctx.tick()
            if i >= ctl.RB_LATENCY - 1 and i - ctl.RB_LATENCY + 1 < len(addrs):
                r = addrs[i - ctl.RB_LATENCY + 1][0]
                v = ctx.get(dut.rb_data)
                got[r.name].append(v - (1 << w) if r.signed and v >> (w - 1) else v)
        for k, v in got.items():
            if v != flat(want[k]):
                where = [i for i, (a, b) in enumerate(zip(v, flat(want[k]))) if a != b][:4]
                bad.append((k, where, [v[i] for i in where], [flat(want[k])[i] for i in where]))
    run(m, bench, clocked=True)
    assert not bad, bad[:6]
