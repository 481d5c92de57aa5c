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
per tick), one tick ahead of the simulator on the second core (inside the cocotb-embedded
interpreter numba's dispatch was measured at about 0.6 ms per call, against 26 us in a plain
interpreter, while each controller's constants had a class of their own; not measured since
they have one class, `model.controller.GoldenConstants`).

Environment: SNN_CTRL_LOOP_TICKS (default 40000: the first completed neuron and cut rules come
after 20.8 s and 36.7 s of exp1), SNN_CTRL_RANDOM_TICKS (default 20000), SNN_CTRL_FULL_TICKS /
SNN_CTRL_FULL_EVERY (full state every tick for the first FULL_TICKS ticks, then every
FULL_EVERY-th; defaults: every tick at P = 1, every 4th at P = 4, `BUILDS`).
"""

from __future__ import annotations

import functools
import json
import os
import random
import subprocess
import sys
import time

from dataclasses import replace

import cocotb
import numpy as np
import pytest
from cocotb.triggers import FallingEdge, RisingEdge
from cocotb.utils import get_sim_time

from cocotb_tests.runner import CLOCK_PERIOD_NS, REPO, Tb, run_cocotb, stimulus_seed
from hdl import schedule
from hdl.controller import (EP_FIELDS, INDEX_BITS, RB_LATENCY, REGION, REGIONS, TID, Controller,
                            has_hold, term_info)
from model import topology as T
from model.blocks.learning import FORWARD, HOLD_REGIME, HOLD_TICKS, HOLD_VALUE, TURN_KEPT
from model.blocks.receptors import turn_regime
from model.controller import GoldenController
from model.fixed import ONE, derive
from model.frame import N_SONARS, SensorFrame
from model.params import DEFAULT, paper_protocol

SEED = 0                  # controller seed (movement orders), also the closed-loop run's seed
LOOP_TICKS = int(os.environ.get("SNN_CTRL_LOOP_TICKS", "40000"))
RANDOM_TICKS = int(os.environ.get("SNN_CTRL_RANDOM_TICKS", "20000"))
FULL_TICKS = int(os.environ.get("SNN_CTRL_FULL_TICKS", str(10 ** 9)))
FULL_EVERY = int(os.environ.get("SNN_CTRL_FULL_EVERY", "1"))
CHECKPOINTS = 4           # readback-port comparisons per stream (plus one after reset, one at end)
FRAME_TICKS = 10          # sim.loop: one sensor frame per 10 ms physics step

# golden State fields compared after every (full) tick; the static tables via the readback port
FIELDS = ("rec_phase", "tx", "ty", "tu", "t_live", "nv", "nref", "n_live", "n_in", "spk_out",
          "act", "active", "map2", "cnt2", "map3", "cnt3", "l5_conn", "complete", "ase", "epoch",
          "cut", "r_prev", "v_prev", "ep", "motor", "clock")
STATIC = ("t_src", "t_cls", "n_cls", "order")
CLOCK_BITS = 32
HEADER = 10               # d_left, d_front, d_right, sonar, follow, move, 3 live counts, full


# Two builds: the controller's parameters, and a learning stress test (40-ms epochs,
# eta = 120 nA) in which neurons complete, every cut rule fires and ASE saturates at 0 and at
# 255 nA within 15 000 ticks (with the real parameters saturation never happens, and in the
# 40-s closed loop one neuron completes)
CONFIGS = {
    "default": DEFAULT,
    # with the variants off (`paper_protocol`), so the RTL without them stays verified too
    "learning_stress": replace(paper_protocol(), learning=replace(paper_protocol().learning,
                                                                  epoch_ms=40, eta_na=120.0)),
}
STRESS_TICKS = int(os.environ.get("SNN_CTRL_STRESS_TICKS", "15000"))
# The protocol variants measured best (docs/learning.md: hysteresis 2048, winner-change
# interruption, 300-ms hold, regime from the start, relearning, the turn scored on its change),
# with 500-ms epochs, eta 120 nA and relearning after 200 ms, so that every variant acts within
# either stream (golden counts at seed 0 / stimulus seed 1: closed loop, 30 000 ticks, 4
# winner-change marks, 4 interruptions, 27 delayed starts, 1 relearning (at tick 28 246), 2
# latched regimes, 9 turns scored from a start value other than 6; random, 25 000 ticks, 6, 3,
# 13, 1, 2, 14). With 40-ms epochs a layer-4 winner never changes within an episode; longer
# ones complete no neuron to relearn.
# (15) and the turn regimes are the paper's (160 ms at zero, 0.9 / 1.1 m): with the defaults'
# (159 ms, 0.95 / 1.15 m) no turn epoch of the closed-loop stream ends on a regime other than
# its latched one, in 45 000 ticks.
CONFIGS["variants"] = replace(
    DEFAULT, activity=replace(DEFAULT.activity, hysteresis=2048),
    receptors=replace(DEFAULT.receptors, isi_at_zero_ms=160.0),
    learning=replace(DEFAULT.learning, epoch_ms=500, eta_na=120.0,
                     interrupt_on_winner_change=True, start_hold_ms=300, regime_from_start=True,
                     relearn_after_ms=200, turn_from_start=True, turn_near_m=0.9,
                     turn_far_m=1.1))
# The same with hysteresis 8: with 2048 a challenger's trace never exceeds the incumbent's by
# exactly the hysteresis (it passes it by a spike's increment), so the comparison's boundary
# case is never decided; with 8 it is (3 times in the first 10 000 random ticks at stimulus
# seed 1). It also scores the turn rewards against the layer-1 regime (regime_from_layer1, off
# in the best combination, docs/learning.md)
CONFIGS["variants_boundary"] = replace(
    CONFIGS["variants"], activity=replace(CONFIGS["variants"].activity, hysteresis=8),
    learning=replace(CONFIGS["variants"].learning, regime_from_layer1=True))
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


def golden(name: str | None = None) -> GoldenController:
    return GoldenController(params=CONFIGS[name or config_name()], seed=SEED)


def fields(name: str | None = None) -> tuple[str, ...]:
    """The state compared: FIELDS, and the variants' state H (``hold``) if the build has it."""
    return FIELDS + (("hold",) if has_hold(derive(CONFIGS[name or config_name()])) else ())


def lanes() -> int:
    return int(os.environ.get("SNN_CTRL_LANES", "1"))


def make_controller(name: str = "default", lanes: int = 1) -> Controller:
    return Controller(fixed=derive(CONFIGS[name]), seed=SEED, clock_bits=CLOCK_BITS, lanes=lanes)


# ---- golden side (worker process) ---------------------------------------------------------------

def golden_state(g: GoldenController) -> dict[str, np.ndarray]:
    S = g.state
    out = {k: np.asarray(getattr(S, k)).reshape(-1).astype(np.int64) for k in FIELDS + STATIC
           if k != "clock"}
    out["clock"] = np.array([int(S.clock[0]) % (1 << CLOCK_BITS)], np.int64)
    out["hold"] = np.array(g.hold, np.int64)
    return out


def state_sizes() -> dict[str, int]:
    g = golden()
    st = golden_state(g)
    return {k: st[k].size for k in fields()}


def encode(g: GoldenController, mm, sonar: int, follow: int) -> SensorFrame:
    """The SensorFrame whose golden encoding is the hardware's frame (distances clamped)."""
    frame = SensorFrame(*(d / 1000.0 for d in mm), sonar, follow)
    enc = g.encode(frame)
    assert list(enc) == [min(d, g.fixed.d_max_mm) for d in mm] + [sonar, follow], (mm, enc)
    return frame


# the closed-loop stimulus drives the robot at 0.2 m/s and 0.3 rad/s, the speeds it was first
# recorded at (twice sim.robot's defaults now), without the safety limiter (sim.limiter, which
# came later): more changes of situation per tick to compare
STIMULUS_SPEEDS = {"forward_speed": 0.2, "turn_rate": 0.3}


def closed_loop_frames(n_ticks: int, name: str = "default"):
    """exp1, golden backend with configuration ``name``, seed SEED, the robot at
    STIMULUS_SPEEDS: the recorded per-step sensor frames (mm, as encoded)."""
    from sim.loop import run_experiment
    steps = -(-n_ticks // FRAME_TICKS)
    r = run_experiment("exp1", golden(name), duration_s=steps * FRAME_TICKS / 1000.0, seed=SEED,
                       period_ms=FRAME_TICKS, limiter=False, **STIMULUS_SPEEDS)
    g = GoldenController(seed=SEED)
    follow = int(r.arena.follow)
    for k in range(r.steps):
        frame = SensorFrame(float(r.d_left[k]), float(r.d_front[k]), float(r.d_right[k]),
                            int(r.closest_sonar[k]), follow)
        mm = tuple(int(v) for v in g.encode(frame)[:3])
        yield FRAME_TICKS, mm, int(r.closest_sonar[k]), follow


def random_frames(rng: random.Random, d_max: int):
    """Situations held 10 ms to 9 s (frames of 10 ticks with jitter, sometimes 1-tick frames),
    distances 0..2047 (above d_max clamped), sonar changes, follow-side changes."""
    over = (1 << d_max.bit_length()) - 1
    while True:
        hold = rng.choice((1, 10, 10, 100, 300)) * rng.randrange(1, 30)
        base = [rng.randrange(0, d_max + 1) for _ in range(3)]
        if rng.random() < 0.2:
            base[rng.randrange(3)] = rng.choice((0, d_max, over))
        sonar = rng.randrange(N_SONARS)
        follow = rng.randrange(2) if rng.random() < 0.3 else 0
        step = 1 if rng.random() < 0.1 else FRAME_TICKS
        for _ in range(0, hold, step):
            mm = tuple(min(over, max(0, b + rng.randrange(-30, 31))) for b in base)
            if rng.random() < 0.05:
                sonar = rng.randrange(N_SONARS)
            yield step, mm, sonar, follow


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
        if self.ep[0]:
            j = int(self.ep[1])
            l1 = any(S.active[T.L1_CLUSTERS[i]] != self.ep[5 + i] for i in range(4))
            self.l1_flag |= l1
            winner = S.active[T.C_L4[j // T.N_L3]] != T.L4_BASE[0] + j
            c["winner_marked"] += int(winner and not l1 and not self.ep[4])
            if not S.ep[0] and S.epoch[j, self.ep[2]] < g.fixed.epochs and not self.l1_flag:
                c["winner_interrupted"] += 1
            if S.log_n[0] > self.log_n and self.ep[2] != FORWARD:
                c["regime_latched"] += int(self.hold[HOLD_REGIME]
                                           != turn_regime(frame, g.consts))
                # scored on the change since a start whose value was not TURN_KEPT
                c["value_from_start"] += int(bool(g.fixed.turn_from_start)
                                             and self.hold[HOLD_VALUE] != TURN_KEPT)
            if not S.ep[0] or S.ep[3] == 0:
                self.l1_flag = False
        if not self.ep[0] and S.ep[0]:
            c["regime_layer1"] += int(g.hold[HOLD_REGIME] != turn_regime(frame, g.consts))
        if not S.ep[0]:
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

@functools.cache
def _weights(w: int) -> np.ndarray:
    return np.int64(1) << np.arange(w, dtype=np.int64)


def _fields(bits: str, count: int, signed: bool) -> np.ndarray:
    """A vector's binary string (MSB first, as the simulator gives it) as ``count`` equal
    fields, field 0 in the least significant bits."""
    b = np.frombuffer(bits.encode(), np.uint8)[::-1] - ord("0")
    w = len(b) // count
    assert w * count == len(b), (len(b), count)
    v = b.astype(np.int64) if w == 1 else b.reshape(count, w) @ _weights(w)
    if signed:
        v -= (v >> (w - 1)) << w
    return v


def _wide(handle) -> int:
    """A word wider than get_signal_val_long's 32 bits, unsigned."""
    return int(handle.get_signal_val_binstr(), 2)


class Direct:
    """Every state variable straight from the simulator, no clock cycles: the memories element by
    element (the per-lane banks put back into golden index order through the slot maps), the
    registers as the flat vectors Amaranth emits (names: docs/hardware.md). Uses cocotb's raw
    simulator handles (``_handle``): the public ``.value`` costs several times more per
    element. A full read (`read`) takes the live slots of the memories it needs (the banks of
    `BANKED`, t_slot, connection_slot_of) and unpacks the registers with numpy."""

    REGISTERS = ("spk_out", "n_live", "t_live", "active", "map2", "map3", "cnt2", "cnt3",
                 "l5_conn", "complete", "epoch", "cut", "ep_run", "ep_j", "ep_m", "ep_t",
                 "ep_chg", "ep_l1", "motor_latch", "motor_win", "motor_fired", "clock",
                 "t_count", "n_count")
    BANKED = ("tx", "ty", "tu", "nv", "nref", "act", "nw", "ase")   # read by `read`, per lane
    PACKED = {"r_prev": False, "v_prev": True}    # 3 values per word (signed?)
    BANKS = BANKED + ("ti",)                      # ti: checked by `stale_copies`
    MAPS = ("t_slot", "connection_slot_of")
    HOLD = ("hold_winner", "hold_ticks", "hold_regime", "hold_out", "hold_value")

    @staticmethod
    def copies_of(lanes: int) -> dict[str, str]:
        """The neuron and layer-5 passes' copies of y: copy (r, b) must equal ty_b."""
        return {f"y{r}_{b}": f"ty_{b}" for r in range(2 * lanes) for b in range(lanes)}

    @classmethod
    def signals(cls, lanes: int) -> dict[str, tuple[str, ...]]:
        """What `Direct` reads, by submodule (`run_cocotb`'s ``public``): the banks of every
        lane, y's copies, the packed and map memories, the registers."""
        banks = [f"{k}_{b}" for k in cls.BANKS for b in range(lanes)]
        return {"core": tuple(banks) + tuple(cls.copies_of(lanes)) + tuple(cls.PACKED)
                + cls.MAPS + cls.REGISTERS + cls.HOLD, "core.receptors": ("phase",)}

    def __init__(self, dut, lanes: int, hold: bool):
        core = dut.core
        self.lanes = P = lanes
        depth = {"t": -(-T.N_TERMINALS // P), "n": -(-T.N_NEURONS // P),
                 "a": -(-3 * T.N_L4 // P)}
        self.banks = {f"{k}_{b}": depth["a" if k == "ase" else "t" if k[0] == "t" else "n"]
                      for k in self.BANKS for b in range(P)}
        self.copies = self.copies_of(P)
        self.banks.update({k: depth["t"] for k in self.copies})
        self.banks.update(r_prev=T.N_L4, v_prev=T.N_L4, t_slot=T.N_TERMINALS,
                          connection_slot_of=T.N_L4)
        self.mem = {k: [getattr(core, k)[i]._handle for i in range(d)]
                    for k, d in self.banks.items()}
        self.width = {k: len(getattr(core, k)[0]) for k in self.banks}
        # the memories `read` needs, one reader per word
        self.reader = {k: self._readers(k) for k in
                       list(self.MAPS) + [f"{k}_{b}" for k in self.BANKED for b in range(P)]}
        # the variants' state H, where the build has it (the counters only if their variant is
        # on; golden 0 otherwise)
        self.hold = [k for k in self.HOLD if hold and hasattr(core, k)]
        names = self.REGISTERS + tuple(self.hold)
        self.reg = {k: getattr(core, k)._handle for k in names}
        self.phase = core.receptors.phase._handle

    def _readers(self, k) -> list:
        """One call per word of memory k, its value as an unsigned int."""
        if self.width[k] <= 32:
            return [h.get_signal_val_long for h in self.mem[k]]
        return [functools.partial(_wide, h) for h in self.mem[k]]

    def _mem(self, k):
        return [f() for f in self._readers(k)]

    def _reg(self, k, count=1, signed=False) -> np.ndarray:
        bits = self.reg[k].get_signal_val_binstr()
        if count == 1 and not signed:
            return np.array([int(bits, 2)], np.int64)
        return _fields(bits, count, signed)

    def _slots(self, name: str) -> list[int]:
        """A banked memory in slot order (slot s = address s // P in bank s % P)."""
        P = self.lanes
        banks = [self._mem(f"{name}_{b}") for b in range(P)]
        return [banks[s % P][s // P] for s in range(len(banks[0]) * P)]

    def stale_copies(self) -> list[str]:
        """The y copies whose contents differ from their bank (ty_b), and "ti" if a live slot's
        terminal info word is not its terminal's (`term_info` of t_slot)."""
        stale = [k for k, bank in self.copies.items() if self._mem(k) != self._mem(bank)]
        t_count = int(self._reg("t_count")[0])
        t_slot = self._mem("t_slot")[:t_count]
        if self._slots("ti")[:t_count] != [term_info(k) for k in t_slot]:
            stale.append("ti")
        return stale

    def _words(self, k: str, n: int) -> np.ndarray:
        """The first n words of memory k."""
        return np.array([f() for f in self.reader[k][:n]], np.int64)

    def _live(self, k: str, n: int) -> np.ndarray:
        """Slots 0..n-1 of banked memory k (slot s = address s // P in bank s % P)."""
        P = self.lanes
        per = -(-n // P)
        words = np.array([f() for b in range(P) for f in self.reader[f"{k}_{b}"][:per]],
                         np.int64)
        return words.reshape(P, per).T.reshape(-1)[:n]

    def read(self) -> dict[str, np.ndarray]:
        """The state; of the memories only the live slots (the golden state of a slot that is
        not live is its rest value, whatever the word holds, so the others are not read)."""
        out = {}
        # terminals: slots 0..t_count-1 hold the live ones (t_slot: terminal of each slot)
        t_count = int(self._reg("t_count")[0])
        t_slot = self._words("t_slot", t_count)
        for k, rest in (("tx", int(ONE)), ("ty", 0), ("tu", 0)):
            v = np.full(T.N_TERMINALS, rest, np.int64)
            v[t_slot] = self._live(k, t_count)
            out[k] = v
        # neurons: slots 0..n_count-1 (slot word: in0, in1 as terminal slots or -1, neuron)
        n_count = int(self._reg("n_count")[0])
        word = self._live("nw", n_count)
        w = TID.width
        n = word >> 2 * w
        n_in = np.full((T.N_NEURONS, 2), -1, np.int64)
        for i in range(2):
            slot = (word >> w * i) & ((1 << w) - 1)
            slot -= (slot >> (w - 1)) << w
            # a slot past the live ones names no terminal: a value no golden n_in holds
            n_in[n, i] = np.where(slot < 0, -1, np.where(
                slot < t_count, t_slot[np.minimum(slot, t_count - 1)], T.N_TERMINALS + slot))
        for k in ("nv", "nref", "act"):
            v = np.zeros(T.N_NEURONS, np.int64)
            v[n] = self._live(k, n_count)
            out[k] = v
        out["n_in"] = n_in.reshape(-1)
        # ASE by item 3 l + m of the connection slot l of j (0 while j is not connected)
        l5_conn = self._reg("l5_conn", T.N_L4)
        j = np.flatnonzero(l5_conn)
        ase = np.zeros((T.N_L4, 3), np.int64)
        if j.size:
            item = 3 * self._words("connection_slot_of", T.N_L4)[j, None] + np.arange(3)
            ase[j] = self._live("ase", int(item.max()) + 1)[item]
        out["ase"] = ase.reshape(-1)
        for k, sg in self.PACKED.items():   # word N-1 first: word 0 in the low bits
            out[k] = _fields("".join([h.get_signal_val_binstr() for h in self.mem[k][::-1]]),
                             3 * T.N_L4, sg)
        for k, count in (("spk_out", T.N_NEURONS), ("n_live", T.N_NEURONS),
                         ("t_live", T.N_TERMINALS), ("complete", T.N_L4), ("cut", 3 * T.N_L4),
                         ("epoch", 3 * T.N_L4), ("cnt2", 2), ("cnt3", 2)):
            out[k] = self._reg(k, count)
        out["l5_conn"] = l5_conn
        for k, count in (("active", T.N_CLUSTERS), ("map2", 2 * T.N_L2), ("map3", 2 * T.N_L3)):
            out[k] = self._reg(k, count, True)
        out["ep"] = np.concatenate([self._reg("ep_run"), self._reg("ep_j"), self._reg("ep_m"),
                                    self._reg("ep_t"), self._reg("ep_chg"),
                                    self._reg("ep_l1", 4, True)])
        out["motor"] = np.concatenate([self._reg("motor_latch"), self._reg("motor_win"),
                                       self._reg("motor_fired")])
        out["clock"] = self._reg("clock")
        if self.hold:
            h = self.hold
            zeros = np.zeros(2, np.int64)
            out["hold"] = np.concatenate([
                self._reg("hold_winner", 2, True),
                self._reg("hold_ticks", 2) if "hold_ticks" in h else zeros,
                self._reg("hold_regime") - 1,
                self._reg("hold_out") if "hold_out" in h else zeros[:1],
                self._reg("hold_value") if "hold_value" in h else zeros[:1]])
        out["rec_phase"] = _fields(self.phase.get_signal_val_binstr(), 5, False)
        return out


async def readback_all(tb: Tb, rb_width: int, names) -> dict[str, np.ndarray]:
    """The regions ``names`` through the readback port, one address per cycle (pipelined)."""
    dut = tb.dut
    regions = [r for r in REGIONS if r.name in names]
    addrs = [(r, (r.number << INDEX_BITS) | (row * r.stride + col))
             for r in regions for row in range(r.depth // r.stride) for col in range(r.columns)]
    vals = []
    for i in range(len(addrs) + RB_LATENCY):
        if i < len(addrs):
            dut.rb_addr.value = addrs[i][1]
        await RisingEdge(dut.clk)
        if i >= RB_LATENCY:
            vals.append(tb.get("rb_data"))
    out: dict[str, list[int]] = {r.name: [] for r in regions}
    for (r, _), v in zip(addrs, vals):
        if r.signed and v >> (rb_width - 1):
            v -= 1 << rb_width
        out[r.name].append(v)
    return {k: np.array(v, np.int64) for k, v in out.items()}


def same(rtl: dict, gold: dict, names) -> bool:
    """Every field of ``names`` equal: one comparison of the concatenations (`compare` then
    says where they differ)."""
    if any(rtl[k].shape != gold[k].shape for k in names):
        return False
    return np.array_equal(np.concatenate([rtl[k] for k in names]),
                          np.concatenate([gold[k] for k in names]))


def compare(rtl: dict, gold: dict, names, tick: int, log, errors: list) -> int:
    """The fields of ``names`` that differ (counted; the first few logged and kept)."""
    bad = 0
    for k in names:
        a, b = rtl[k], gold[k]
        if a.shape != b.shape or not np.array_equal(a, b):
            bad += 1
            if len(errors) < 12:
                where = np.flatnonzero(a != b)[:6] if a.shape == b.shape else None
                errors.append(f"tick {tick}: {k} differs" + (
                    f" at {list(where)}: rtl {list(a[where])} golden {list(b[where])}"
                    if where is not None else f": shapes {a.shape} {b.shape}"))
                log.error(errors[-1])
    return bad


class Run:
    """The DUT and the golden worker, one tick at a time."""

    def __init__(self, dut):
        self.dut = dut
        self.tb = Tb(dut)
        self.golden = Golden()
        self.rb_width = len(dut.rb_data)
        g0 = golden()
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
    shortest = schedule.cycles_per_tick(*schedule.live_counts(golden().state), lanes=lanes())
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
