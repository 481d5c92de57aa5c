# amaranth: UnusedElaboratable=no
"""The whole controller (`hdl.controller.Controller`) against `model.controller.GoldenController`,
tick by tick.

Seven Verilator builds (controller seed 0; `BUILDS`): the controller's parameters (first three
cocotb tests), a learning stress configuration (``learning_stress``) and the protocol variants
(``variants``), each at P = 1 and P = 4 lanes (SNN_CTRL_LANES), and ``variants_boundary`` at
P = 1; every cocotb test starts from a reset (which also checks the INIT sweep):

* ``closed_loop``: the sensor frames of a closed-loop golden run on arena exp1 (`sim.loop`,
  one frame per 10 ticks), SNN_CTRL_LOOP_TICKS ticks;
* ``random_frames``: random situations held 10 ms to 9 s with per-frame jitter, one-tick frames,
  distances past d_max (clamped), follow-side changes, SNN_CTRL_RANDOM_TICKS ticks;
* ``overrun_and_reset``: tick requests while busy (during the INIT sweep and during a tick) set
  the sticky ``overrun`` and are ignored; a reset in the middle of a tick restarts from the
  initial state;
* ``learning_stress``: the paper's protocol (the variants off), 40-ms epochs and eta = 120 nA
  (`CONFIGS`), random frames: completions, every cut rule, ASE saturation at both ends,
  SNN_CTRL_STRESS_TICKS ticks;
* ``variants_closed_loop``, ``variants_random``: the best combination of protocol variants
  (`CONFIGS`: hysteresis, winner-change interruption, start hold, regime from start, relearning,
  the turn scored on its change; 500-ms epochs, relearning after 200 ms), a closed loop of that
  configuration on exp1 and random frames, SNN_CTRL_VARIANT_LOOP_TICKS /
  SNN_CTRL_VARIANT_TICKS ticks each; the variants' state H is compared as well (``hold``), and
  the golden model's count of what each variant did (`VariantEvents`) must be nonzero for each;
* ``variants_boundary`` (P = 1 only): the same with hysteresis 8, SNN_CTRL_BOUNDARY_TICKS random
  ticks, in which the hysteresis comparison meets its boundary (a difference of exactly 8).

For every tick: the motor output (so every change of it falls on the golden tick; the changes
are counted), ``done`` arriving exactly `hdl.schedule.cycles_per_tick(..., lanes=P)` cycles after
the request (live counts of the golden state at the start of the tick) and
``overrun`` are checked, and every state variable of ``GoldenController.state`` (except the
ASE log) is read directly from the simulator's memories and registers and compared; at
checkpoints the whole state and the static tables (t_src, t_cls, n_cls, order) are also read
through the readback port ``rb_addr`` / ``rb_data``.

The golden model runs in a worker process (`golden_worker`, ``GoldenController.run(frame, 1)``
per tick), one tick ahead of the simulator on the second core, so that its ticks overlap the
simulator's.

Environment: SNN_CTRL_LOOP_TICKS (default 40000: the first cut comes after 21.2 s of exp1; with
4-s epochs no neuron completes in it, which the learning stress streams cover),
SNN_CTRL_RANDOM_TICKS (default 20000), SNN_CTRL_FULL_TICKS / SNN_CTRL_FULL_EVERY (full state
every tick for the first FULL_TICKS ticks, then every FULL_EVERY-th; defaults: every tick at
P = 1, every 4th at P = 4, `BUILDS`).
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import time

import cocotb
import numpy as np
import pytest
from cocotb.triggers import FallingEdge, RisingEdge
from cocotb.utils import get_sim_time

from cocotb_tests.stimulus import (CONFIGS, closed_loop_frames, golden, make_controller,
                                   random_frames)
from hdl import schedule
from hdl.controller import REGION, Controller, has_hold
from hdl.verilated.cocotb_runner import CLOCK_PERIOD_NS, REPO, Tb, run_cocotb, stimulus_seed
from hdl.verilated.probe import (FIELDS, STATIC, Direct, compare, encode, golden_state,
                                 readback_all, same)
from model import topology as T
from model.blocks.learning import FORWARD, HOLD_REGIME, HOLD_TICKS, HOLD_VALUE, TURN_KEPT
from model.blocks.receptors import turn_regime
from model.controller import GoldenController
from model.fixed import derive
from model.params import DEFAULT
from model.state import EP_CHANGED, EP_FIELDS, EP_L1, EP_L4, EP_MOVEMENT, EP_RUNNING, EP_TICK

LOOP_TICKS = int(os.environ.get("SNN_CTRL_LOOP_TICKS", "40000"))
RANDOM_TICKS = int(os.environ.get("SNN_CTRL_RANDOM_TICKS", "20000"))
FULL_TICKS = int(os.environ.get("SNN_CTRL_FULL_TICKS", str(10 ** 9)))
FULL_EVERY = int(os.environ.get("SNN_CTRL_FULL_EVERY", "1"))
CHECKPOINTS = 4           # readback-port comparisons per stream (plus one after reset, one at end)
HEADER = 10               # d_left, d_front, d_right, sonar, follow, move, 3 live counts, full

STRESS_TICKS = int(os.environ.get("SNN_CTRL_STRESS_TICKS", "15000"))
VARIANT_CONFIGS = ("variants", "variants_boundary")
VARIANT_LOOP_TICKS = int(os.environ.get("SNN_CTRL_VARIANT_LOOP_TICKS", "30000"))
VARIANT_TICKS = int(os.environ.get("SNN_CTRL_VARIANT_TICKS", "25000"))
BOUNDARY_TICKS = int(os.environ.get("SNN_CTRL_BOUNDARY_TICKS", "10000"))
# what the golden model's variants did in a stream (`VariantEvents`)
EVENTS = ("hysteresis_kept", "winner_marked", "winner_interrupted", "hold_delayed",
          "relearned", "regime_latched", "value_from_start", "regime_layer1",
          "hysteresis_boundary")
VARIANTS_BEST = EVENTS[:-2]   # those of the best combination, which the `variants` build runs


def config_name() -> str:
    return os.environ.get("SNN_CTRL_CONFIG", "default")


def fields(name: str | None = None) -> tuple[str, ...]:
    """The state compared: FIELDS, and the variants' state H (``hold``) if the build has it."""
    return FIELDS + (("hold",) if has_hold(derive(CONFIGS[name or config_name()])) else ())


def lanes() -> int:
    return int(os.environ.get("SNN_CTRL_LANES", "1"))


# ---- golden side (worker process) ---------------------------------------------------------------

def state_sizes() -> dict[str, int]:
    g = golden(config_name())
    st = golden_state(g)
    return {k: st[k].size for k in fields()}


class VariantEvents:
    """Counts, from the golden state before and after each tick, what the protocol variants did
    (`EVENTS`): a cluster's active neuron kept by hysteresis against its plain argmax; a
    cluster's argmax exceeding the incumbent's trace by exactly the hysteresis; an epoch's
    changed flag set by a winner change alone (the layer-1 actives unchanged, flag not yet set);
    an episode interrupted where the paper's rule (layer-1 change) would not have; a start
    blocked by the hold (no episode after the tick, a firing unfinished connected winner that
    had not held long enough); a completed neuron relearned; a turn epoch ending with a latched
    regime that differs from this tick's; an episode started on a layer-1 regime that differs
    from its distances'."""

    def __init__(self, g: GoldenController):
        self.g = g
        self.count = dict.fromkeys(EVENTS, 0)
        self.l1_flag = False          # the epoch's changed flag under the paper's rule alone
        self.before()

    def before(self):
        S = self.g.state
        self.ep = np.array(S.ep)
        self.active = np.array(S.active)
        self.complete = np.array(S.complete)
        self.l5_conn = np.array(S.l5_conn)
        self.hold = np.array(self.g.hold)
        self.log_n = int(S.log_n[0])

    def after(self, frame: np.ndarray):
        g, S, c = self.g, self.g.state, self.count
        for cl in range(T.N_CLUSTERS):
            lo, n = T.CLUSTER_BASE[cl], T.CLUSTER_SIZE[cl]
            a = S.act[lo:lo + n] * S.n_live[lo:lo + n]
            plain = lo + int(np.argmax(a)) if a.max() > 0 else -1
            c["hysteresis_kept"] += int(S.active[cl] != plain)
            inc = self.active[cl]
            c["hysteresis_boundary"] += int(inc >= 0 and plain != inc and S.act[inc] > 0 and
                                            a.max() - S.act[inc] == g.fixed.act_hysteresis)
        if self.ep[EP_RUNNING]:
            j = int(self.ep[EP_L4])
            l1 = any(S.active[T.L1_CLUSTERS[i]] != self.ep[EP_L1 + i] for i in range(4))
            self.l1_flag |= l1
            winner = S.active[T.C_L4[j // T.N_L3]] != T.L4_BASE[0] + j
            c["winner_marked"] += int(winner and not l1 and not self.ep[EP_CHANGED])
            if (not S.ep[EP_RUNNING] and S.epoch[j, self.ep[EP_MOVEMENT]] < g.fixed.epochs
                    and not self.l1_flag):
                c["winner_interrupted"] += 1
            if S.log_n[0] > self.log_n and self.ep[EP_MOVEMENT] != FORWARD:
                c["regime_latched"] += int(self.hold[HOLD_REGIME]
                                           != turn_regime(frame, g.consts))
                # scored on the change since a start whose value was not TURN_KEPT
                c["value_from_start"] += int(bool(g.fixed.turn_from_start)
                                             and self.hold[HOLD_VALUE] != TURN_KEPT)
            if not S.ep[EP_RUNNING] or S.ep[EP_TICK] == 0:
                self.l1_flag = False
        if not self.ep[EP_RUNNING] and S.ep[EP_RUNNING]:
            c["regime_layer1"] += int(g.hold[HOLD_REGIME] != turn_regime(frame, g.consts))
        if not S.ep[EP_RUNNING]:
            for side in range(2):
                n = S.active[T.C_L4[side]]
                j = n - T.L4_BASE[0]
                if (n >= 0 and S.spk_out[n] and self.l5_conn[j] and not S.complete[j]
                        and g.hold[HOLD_TICKS + side] < g.fixed.start_hold_ticks):
                    c["hold_delayed"] += 1
        c["relearned"] += int(((self.complete == 1) & (S.complete == 0)).sum())
        self.before()


def golden_worker():
    """Read stream requests (JSON lines) on stdin; for each, step a fresh GoldenController one
    tick at a time and write per tick an int64 header (frame, move, live counts at the start of
    the tick, full flag) and, if full, the flat state (FIELDS order); then a trailer (header of
    -1) with a summary."""
    out = sys.stdout.buffer
    for line in sys.stdin:
        req = json.loads(line)
        g = golden(req["config"])
        names = fields(req["config"])
        events = VariantEvents(g) if req["config"] in VARIANT_CONFIGS else None
        n = req["n_ticks"]
        if req["kind"] == "closed_loop":
            frames = closed_loop_frames(n, req["config"])
        else:
            frames = random_frames(random.Random(req["seed"]), g.fixed.d_max_mm)
        t = 0
        for hold, mm, sonar, follow in frames:
            for _ in range(hold):
                if t >= n:
                    break
                counts = schedule.live_counts(g.state)
                frame = encode(g, mm, sonar, follow)
                move = int(g.run(frame, 1))
                if events:
                    events.after(g.encode(frame))
                t += 1
                full = (t <= req["full_ticks"] or t % req["full_every"] == 0
                        or t % req["checkpoint_every"] == 0 or t == n)
                out.write(np.array(list(mm) + [sonar, follow, move] + list(counts) + [int(full)],
                                   np.int64).tobytes())
                if full:
                    st = golden_state(g)
                    out.write(np.concatenate([st[k] for k in names]).tobytes())
            if t >= n:
                break
        S = g.state
        summary = [int(S.cnt2[0]), int(S.cnt2[1]), int(S.cnt3[0]), int(S.cnt3[1]),
                   int(S.l5_conn.sum()), int(S.complete.sum()), int(S.cut.sum()),
                   int(S.epoch.sum())] + [events.count[k] if events else 0 for k in EVENTS]
        out.write(np.array([-1] * HEADER + summary, np.int64).tobytes())
        out.flush()


class Golden:
    """The cocotb side of the worker: one process for the whole session (numba compiles the
    kernel once), started early so that the compile overlaps the build's first test."""

    _proc = None

    def __init__(self):
        if Golden._proc is None or Golden._proc.poll() is not None:
            Golden._proc = subprocess.Popen(
                [sys.executable, "-c", "from cocotb_tests.test_controller import golden_worker;"
                 " golden_worker()"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                cwd=str(REPO), bufsize=1 << 20)
        self.proc = Golden._proc
        self.sizes = state_sizes()
        self.size = sum(self.sizes.values())

    def request(self, kind: str, n_ticks: int, seed: int = 0, checkpoint_every: int = 10 ** 9):
        req = dict(config=config_name(), kind=kind, n_ticks=n_ticks, seed=seed,
                   full_ticks=FULL_TICKS,
                   full_every=FULL_EVERY, checkpoint_every=checkpoint_every)
        self.proc.stdin.write((json.dumps(req) + "\n").encode())
        self.proc.stdin.flush()

    def _read(self, n: int) -> np.ndarray:
        buf = self.proc.stdout.read(8 * n)
        if len(buf) != 8 * n:
            raise RuntimeError(f"golden worker ended (exit {self.proc.poll()})")
        return np.frombuffer(buf, np.int64)

    def next(self):
        """(header, state dict or None), or (None, summary) after the last tick."""
        h = self._read(HEADER)
        if h[0] == -1:
            return None, self._read(8 + len(EVENTS))
        state = None
        if h[9]:
            flat = self._read(self.size)
            state, i = {}, 0
            for k in self.sizes:
                state[k] = flat[i:i + self.sizes[k]]
                i += self.sizes[k]
        return h, state


# ---- RTL side ----------------------------------------------------------------------------------


class Run:
    """The DUT and the golden worker, one tick at a time."""

    def __init__(self, dut):
        self.dut = dut
        self.tb = Tb(dut)
        self.golden = Golden()
        self.rb_width = len(dut.rb_data)
        g0 = golden(config_name())
        self.initial = golden_state(g0)               # the state after reset (no tick run)
        self.static = {k: self.initial[k] for k in STATIC}
        self.fields = fields()
        self.direct = None
        self.errors: list[str] = []
        self.mismatch_ticks = self.full_compares = self.readbacks = 0
        self.cycle_errors = self.motor_errors = self.ticks = 0
        self.motor_changes = self.prev_rtl = self.prev_gold = 0
        self.cycles: list[int] = []
        self.overrun_expected = 0
        self.h = {k: getattr(dut, k) for k in ("tick", "d_left", "d_front", "d_right",
                                               "closest_sonar", "follow")}
        self.raw = {k: getattr(dut, k)._handle for k in ("motor", "overrun", "busy", "done")}

    def get(self, name: str) -> int:
        return self.raw[name].get_signal_val_long()

    async def reset(self, first: bool):
        """Reset (the clock is started on the first call of a cocotb test); the core's reset is
        rst registered (rst_q), then the INIT sweep keeps busy high for INIT_CYCLES cycles."""
        dut = self.dut
        for k in self.h:
            self.h[k].value = 0
        dut.rb_addr.value = 0
        if first:
            await self.tb.start()
        else:
            await FallingEdge(dut.clk)
            dut.rst.value = 1
            await FallingEdge(dut.clk)
            dut.rst.value = 0
        await RisingEdge(dut.clk)
        while self.tb.get("rst_q"):
            await RisingEdge(dut.clk)
        n = 0
        while self.get("busy"):
            n += 1
            await RisingEdge(dut.clk)
        assert n == schedule.init_cycles(lanes()), n
        assert self.get("overrun") == 0
        self.direct = self.direct or Direct(dut, lanes(), "hold" in self.fields)
        self.overrun_expected = 0
        self.ticks = 0
        self.prev_rtl = self.prev_gold = 0          # motor after reset

    async def tick(self, header, state, hold_cycles: int = 1):
        """Request one tick with the header's frame (tick held high for hold_cycles cycles: the
        extra ones are requests while busy) and check it against the golden results."""
        dut, h = self.dut, self.h
        h["d_left"].value, h["d_front"].value, h["d_right"].value = (int(v) for v in header[:3])
        h["closest_sonar"].value = int(header[3])
        h["follow"].value = int(header[4])
        h["tick"].value = 1
        await RisingEdge(dut.clk)
        t0 = get_sim_time("ns")
        for _ in range(hold_cycles - 1):
            await RisingEdge(dut.clk)
        h["tick"].value = 0
        await RisingEdge(dut.done)
        cycles = round((get_sim_time("ns") - t0) / CLOCK_PERIOD_NS) + 1
        self.ticks += 1
        self.cycles.append(cycles)
        want = schedule.cycles_per_tick(*(int(v) for v in header[6:9]), lanes=lanes())
        if cycles != want:
            self.cycle_errors += 1
            if self.cycle_errors <= 5:
                dut._log.error(f"tick {self.ticks}: {cycles} cycles, formula {want} "
                               f"({list(header[6:9])})")
        rtl_motor = self.get("motor")
        changed = (rtl_motor != self.prev_rtl, int(header[5]) != self.prev_gold)
        self.motor_changes += changed[1]
        self.prev_rtl, self.prev_gold = rtl_motor, int(header[5])
        if rtl_motor != header[5] or changed[0] != changed[1]:
            self.motor_errors += 1
            if self.motor_errors <= 5:
                dut._log.error(f"tick {self.ticks}: motor {self.get('motor')} golden {header[5]}")
        assert self.get("overrun") == self.overrun_expected, f"overrun wrong at tick {self.ticks}"
        if state is not None:
            self.full_compares += 1
            rtl = self.direct.read()
            if (not same(rtl, state, self.fields)
                    and compare(rtl, state, self.fields, self.ticks, dut._log, self.errors)):
                self.mismatch_ticks += 1

    async def checkpoint(self, state):
        """The whole state and the static tables through the readback port (DUT idle)."""
        self.readbacks += 1
        stale = self.direct.stale_copies()
        if stale:
            self.mismatch_ticks += 1
            self.errors.append(f"tick {self.ticks}: memory copies stale: {stale}")
            self.dut._log.error(self.errors[-1])
        names = self.fields + STATIC
        rb = await readback_all(self.tb, self.rb_width, names)
        if compare(rb, {**state, **self.static}, names, self.ticks, self.dut._log, self.errors):
            self.mismatch_ticks += 1

    async def stream(self, kind: str, n_ticks: int, label: str, seed: int = 0,
                     long_request_at: int | None = None):
        t_wall = time.perf_counter()
        every = max(1, n_ticks // CHECKPOINTS)
        self.golden.request(kind, n_ticks, seed, checkpoint_every=every)
        await self.checkpoint(self.initial)
        while True:
            header, state = self.golden.next()
            if header is None:
                summary = state
                break
            hold = 3 if self.ticks + 1 == long_request_at else 1
            if hold > 1:
                self.overrun_expected = 1     # checked in tick(): set by the extra requests
            await self.tick(header, state, hold_cycles=hold)
            if self.ticks % every == 0 or self.ticks == n_ticks:
                await self.checkpoint(state)
        assert self.ticks == n_ticks
        self.dut._log.info(
            f"{label}: {self.ticks} ticks in {time.perf_counter() - t_wall:.1f} s; full state "
            f"compared after {self.full_compares} ticks, {self.readbacks} readback-port "
            f"checkpoints; grown: L2 {list(summary[:2])}, L3 {list(summary[2:4])}, "
            f"L5 connections {summary[4]}, complete {summary[5]}, cut {summary[6]}, "
            f"epochs {summary[7]}; cycles/tick {min(self.cycles)}-{max(self.cycles)} "
            f"(mean {np.mean(self.cycles):.0f}); mismatching ticks {self.mismatch_ticks}, "
            f"cycle errors {self.cycle_errors}, motor errors {self.motor_errors} "
            f"(motor changes {self.motor_changes})"
            + (f"; variant events {dict(zip(EVENTS, (int(v) for v in summary[8:])))}"
               if config_name() in VARIANT_CONFIGS else ""))
        self.check()
        return dict(zip(EVENTS, (int(v) for v in summary[8:])))

    def check(self):
        assert self.mismatch_ticks == 0, "\n".join(self.errors)
        assert self.cycle_errors == 0 and self.motor_errors == 0


# ---- cocotb tests -------------------------------------------------------------------------------

DEFAULT_ONLY = config_name() != "default"


@cocotb.test(skip=DEFAULT_ONLY)
async def closed_loop(dut):
    run = Run(dut)
    await run.reset(first=True)
    await run.stream("closed_loop", LOOP_TICKS, "closed loop (exp1)")


@cocotb.test(skip=DEFAULT_ONLY)
async def random_frames_test(dut):
    run = Run(dut)
    await run.reset(first=True)
    await run.stream("random", RANDOM_TICKS, "random frames", seed=stimulus_seed())


@cocotb.test(skip=config_name() != "learning_stress")
async def learning_stress(dut):
    run = Run(dut)
    await run.reset(first=True)
    await run.stream("random", STRESS_TICKS, "learning stress (40-ms epochs, eta 120 nA)",
                     seed=stimulus_seed())


def check_events(events: dict[str, int], need=VARIANTS_BEST):
    """Every variant acted in the stream (`VariantEvents`, from the golden model)."""
    idle = [k for k in need if events[k] == 0]
    assert not idle, f"the stream is too short for these variants to act: {idle} ({events})"


@cocotb.test(skip=config_name() != "variants")
async def variants_closed_loop(dut):
    run = Run(dut)
    await run.reset(first=True)
    check_events(await run.stream("closed_loop", VARIANT_LOOP_TICKS,
                                  "variants, closed loop (exp1)"))


@cocotb.test(skip=config_name() != "variants")
async def variants_random(dut):
    run = Run(dut)
    await run.reset(first=True)
    check_events(await run.stream("random", VARIANT_TICKS, "variants, random frames",
                                  seed=stimulus_seed()))


@cocotb.test(skip=config_name() != "variants_boundary")
async def variants_boundary(dut):
    run = Run(dut)
    await run.reset(first=True)
    check_events(await run.stream("random", BOUNDARY_TICKS, "variants, hysteresis 8",
                                  seed=stimulus_seed()),
                 need=("hysteresis_boundary", "regime_layer1"))


@cocotb.test(skip=DEFAULT_ONLY)
async def overrun_and_reset(dut):
    run = Run(dut)
    tb = run.tb
    dut.tick.value = 0
    await tb.start()
    # a request during the INIT sweep: ignored, overrun set; the sweep runs to its end
    await RisingEdge(dut.clk)
    while tb.get("rst_q"):
        await RisingEdge(dut.clk)
    assert run.get("busy")
    dut.tick.value = 1
    await RisingEdge(dut.clk)
    dut.tick.value = 0
    await RisingEdge(dut.clk)
    assert run.get("overrun") == 1
    # a reset clears it; in tick 300 of a stream the request is held for 3 cycles (2 requests
    # while busy): overrun set, and the stream (one golden tick per request) still matches
    await run.reset(first=False)
    await run.stream("random", 600, "overrun (tick 300)", seed=stimulus_seed() + 1,
                     long_request_at=300)
    # a reset in the middle of a tick: back to the initial state, overrun cleared
    dut.tick.value = 1
    await RisingEdge(dut.clk)
    dut.tick.value = 0
    shortest = schedule.cycles_per_tick(*schedule.live_counts(golden(config_name()).state),
                                       lanes=lanes())
    for _ in range(shortest // 2):          # the network only grows: no tick is shorter
        await RisingEdge(dut.clk)
    assert run.get("busy")
    await run.reset(first=False)
    run.full_compares = run.readbacks = 0
    await run.stream("random", 300, "after a reset mid-tick", seed=stimulus_seed() + 2)


# (configuration, P) -> environment of the run: the whole regression at P = 1 and P = 4. At
# P = 4 the full state is compared after every 4th tick (motor, cycle count and overrun after
# every tick, as at P = 1): the lanes change where the banked memories keep a word, and a word
# kept wrongly stays wrong in the state read 4 ticks later; reading the state costs more than
# the rest of a tick (docs/hardware.md). SNN_CTRL_FULL_EVERY=1 in the environment restores it.
FULL_EVERY_4 = {"SNN_CTRL_FULL_TICKS": "0", "SNN_CTRL_FULL_EVERY": "4"}
BUILDS = {
    ("default", 1): {},
    ("learning_stress", 1): {},
    ("default", 4): FULL_EVERY_4,
    ("learning_stress", 4): FULL_EVERY_4,
    ("variants", 1): {},
    ("variants", 4): FULL_EVERY_4,
    ("variants_boundary", 1): {},
}


@pytest.mark.parametrize("name,lanes", sorted(BUILDS))
def test_controller(name, lanes):
    env = {k: os.environ.get(k, v) for k, v in BUILDS[name, lanes].items()}
    run_cocotb(make_controller(name, lanes), name=f"controller_{name}_p{lanes}",
               test_module="cocotb_tests.test_controller", public=Direct.signals(lanes),
               extra_env={"SNN_CTRL_CONFIG": name, "SNN_CTRL_LANES": str(lanes), **env})


def test_schedule_formula():
    """The formula's terms, the fully grown network's counts and the argument checks."""
    from model.grown import grow_fully
    g = grow_fully(GoldenController())
    assert schedule.live_counts(g.state) == schedule.FULL_NETWORK == (100, 110, 36)
    tail = schedule.CONTROL_START + schedule.CONTROL_CYCLES
    assert (schedule.CONTROL_START, tail, schedule.TERMINAL_DRAIN) == (8, 15, 5)
    for lanes, want in ((1, 108 + 100 + 110 + 6), (2, 54 + 50 + 55 + 6), (4, 27 + 25 + 28 + 6),
                        (8, 14 + 13 + 14 + 6)):
        assert schedule.cycles_per_tick(*schedule.FULL_NETWORK, lanes=lanes) == want
        assert schedule.lower_bound(*schedule.FULL_NETWORK, lanes=lanes) == -(-318 // lanes)
    g0 = GoldenController()
    assert schedule.live_counts(g0.state) == (16, 26, 0)
    assert schedule.cycles_per_tick(16, 26, 0, lanes=1) == 16 + 26 + 6
    assert schedule.cycles_per_tick(16, 26, 0, lanes=8) == 2 + tail     # control-bound
    for bad in ((0, 1, 0), (1, 0, 0), (T.N_NEURONS + 1, 1, 0), (1, 1, -1)):
        with pytest.raises(ValueError):
            schedule.cycles_per_tick(*bad)
    for lanes in (0, 3, 32, True, 2.0):
        with pytest.raises(ValueError, match="lanes"):
            schedule.cycles_per_tick(16, 26, 0, lanes=lanes)
        with pytest.raises(ValueError, match="lanes"):
            Controller(fixed=derive(DEFAULT), lanes=lanes)
    assert len(EP_FIELDS) == len(g0.state.ep) and set(FIELDS + STATIC) <= set(REGION)
