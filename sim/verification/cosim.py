"""The closed loop with the RTL and the golden model in lock step:
``python -m sim.verification.cosim``.

`Lockstep` is a loop controller holding an `hdl.verilated.rtl.RtlController` and a
`model.controller.GoldenController` with the same seed. Both see every frame; the robot drives
with the RTL's command. Per tick it compares

* the motor command (the RTL's ``motor`` port against the golden `run_trace`),
* the RTL's cycle count (request to ``done``) against `hdl.schedule.cycles_per_tick` of the
  golden live counts at the start of the tick (so the live neuron, terminal and layer-5
  connection counts every tick),

and every ``state_every`` ticks (and at the end) every state array of the golden
``State`` (x, y, U, v, refractory, traces, spikes, actives, maps, counts, ASE, epochs, cuts,
r', V', episode, motor latch, clock, receptor phases, the static tables and the ASE log), and
the protocol variants' state H when the build has it, read through the RTL's readback port.
`main` then runs the golden model alone on the same arena and checks that ``trajectory.csv`` is
identical and ``summary.json`` equal but for wall_seconds, timing_s and backend (and the
controller stats, ASE log and grown network included).
Exit status 1 on any mismatch.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hdl import schedule
from hdl.controller import has_hold
from hdl.verilated.build import DEFAULT_DESIGN, LANES
from model.controller import GoldenController
from model.frame import Move, SensorFrame
from model.state import Difference, diff, filled_log
from sim.loop import run_experiment
from sim.output.files import write_run

__all__ = ["Lockstep", "compare_runs", "state_differences", "RUN_ONLY_KEYS", "main"]

# summary.json entries that describe the run rather than its result
RUN_ONLY_KEYS = ("wall_seconds", "timing_s", "backend")


@dataclass
class Tally:
    ticks: int = 0
    motor_mismatches: int = 0
    cycle_mismatches: int = 0
    state_compares: int = 0
    state_mismatches: int = 0
    replayed_steps: int = 0       # steps in which the network grew (golden replayed per tick)
    errors: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(
        ("rtl", "golden", "compare"), 0.0))

    @property
    def mismatches(self) -> int:
        return self.motor_mismatches + self.cycle_mismatches + self.state_mismatches

    def note(self, msg: str) -> None:
        if len(self.errors) < 20:
            self.errors.append(msg)


# the TD log's columns the RTL keeps (it logs no r, no delta)
LOG_COMPARED = ("tick", "l4", "movement", "epoch", "ase")


def state_differences(rtl, golden, *, hold: bool) -> list[Difference]:
    """Where the state of the controller ``rtl`` differs from ``golden``'s (`model.state.diff`):
    every array of the golden ``State``, the log by its columns LOG_COMPARED over the filled
    rows, and with ``hold`` the protocol variants' state H."""
    def compared(c) -> dict:
        out = {k: v for k, v in c.state._asdict().items() if k != "log"}
        out["log"] = filled_log(c.state, LOG_COMPARED)
        if hold:
            out["hold"] = c.hold
        return out
    return diff(compared(rtl), compared(golden))


class Lockstep:
    """RTL and golden model in lock step (see the module docstring); drives with the RTL."""

    backend = "rtl"

    def __init__(self, *, seed: int = 0, state_every: int = 100, lanes: int = LANES):
        from hdl.verilated.rtl import RtlController
        if isinstance(state_every, bool) or not isinstance(state_every, int) or state_every < 1:
            raise ValueError(f"state_every must be a positive integer, not {state_every!r}")
        self.rtl = RtlController(design=replace(DEFAULT_DESIGN, seed=seed, lanes=lanes))
        self.golden = GoldenController(seed=seed)
        self.lanes = lanes
        self.state_every = state_every
        self.tally = Tally()

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        t, g = self.tally, self.golden
        c0 = time.perf_counter()
        want_moves, want_cycles = self._golden(frame, n_ticks)
        c1 = time.perf_counter()
        moves = self.rtl.run_trace(frame, n_ticks)
        cycles = self.rtl.last_cycles
        c2 = time.perf_counter()
        for k in range(n_ticks):
            tick = t.ticks + k + 1
            if moves[k] != want_moves[k]:
                t.motor_mismatches += 1
                t.note(f"tick {tick}: motor rtl {moves[k]} golden {want_moves[k]}")
            if cycles[k] != want_cycles[k]:
                t.cycle_mismatches += 1
                t.note(f"tick {tick}: {cycles[k]} cycles, formula {want_cycles[k]}")
        before = t.ticks
        t.ticks += n_ticks
        if t.ticks // self.state_every != before // self.state_every:
            self.compare_state()
        t.seconds["golden"] += c1 - c0
        t.seconds["rtl"] += c2 - c1
        t.seconds["compare"] += time.perf_counter() - c2
        return Move(int(moves[-1]))

    def _golden(self, frame: SensorFrame, n_ticks: int) -> tuple[list[int], list[int]]:
        """The golden motor command and cycles_per_tick (of the live counts at the start of the
        tick) of each of n_ticks ticks. The live counts never decrease (growth only adds), so
        when they are the same after the step as before it they were so in every tick, and one
        `run_trace` call serves; otherwise the step is replayed tick by tick from a copy of the
        state (numba dispatch per call costs more than the tick itself)."""
        g = self.golden
        before = schedule.live_counts(g.state)
        saved = {k: np.array(v) for k, v in g.state._asdict().items() if k != "log"}
        saved_hold = g.hold.copy()
        moves = [int(m) for m in g.run_trace(frame, n_ticks)]
        if schedule.live_counts(g.state) == before:
            return moves, [self.rtl.design.cycles_per_tick(*before)] * n_ticks
        self.tally.replayed_steps += 1
        for k, v in saved.items():        # rows past log_n are rewritten identically
            getattr(g.state, k)[...] = v
        g.hold[...] = saved_hold
        moves, cycles = [], []
        plain = replace(frame, vetoed=False)          # vetoed concerns the first tick only
        for k in range(n_ticks):
            cycles.append(self.rtl.design.cycles_per_tick(*schedule.live_counts(g.state)))
            moves.append(int(g.run(frame if k == 0 else plain, 1)))
        return moves, cycles

    def compare_state(self) -> None:
        t = self.tally
        t.state_compares += 1
        bad = state_differences(self.rtl, self.golden, hold=has_hold(self.rtl.fixed))
        if bad:
            t.state_mismatches += 1
            t.note(f"tick {t.ticks}: state differs: " + "; ".join(str(d) for d in bad))

    def stats(self) -> dict:
        self.compare_state()
        rtl, gold = self.rtl.stats(), self.golden.stats()
        if rtl != gold:
            self.tally.state_mismatches += 1
            self.tally.note("stats() differ: " + ", ".join(k for k in gold if rtl[k] != gold[k]))
        return rtl


def compare_runs(a: Path, b: Path) -> list[str]:
    """Differences between two run directories: trajectory.csv byte for byte, summary.json
    apart from RUN_ONLY_KEYS."""
    out = []
    if (a / "trajectory.csv").read_bytes() != (b / "trajectory.csv").read_bytes():
        out.append("trajectory.csv differs")
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for k in sorted(set(sa) | set(sb)):
        if k not in RUN_ONLY_KEYS and sa.get(k) != sb.get(k):
            out.append(f"summary.json differs in {k!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.verification.cosim",
                                description=__doc__.splitlines()[0])
    p.add_argument("--arena", default="exp1")
    p.add_argument("--duration", type=float, default=1500.0, help="model seconds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--state-every", type=int, default=100,
                   help="ticks between full-state comparisons (default 100)")
    p.add_argument("--out", default="out/cosim", help="run directories (default out/cosim)")
    p.add_argument("--lanes", type=int, default=LANES,
                   help=f"P, the RTL's lanes (1, 2, 4, 8; default {LANES}, the simulator's)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    lock = Lockstep(seed=args.seed, state_every=args.state_every, lanes=args.lanes)
    lib = lock.rtl.library
    print(f"RTL library {lib.path} ({'built' if lib.built else 'cached'}: "
          f"{lib.build_seconds:.1f} s)")
    r = run_experiment(args.arena, lock, duration_s=args.duration, seed=args.seed,
                       progress=not args.no_progress)
    out = Path(args.out)
    rtl_dir = write_run(r, out)
    g = run_experiment(args.arena, "golden", duration_s=args.duration, seed=args.seed,
                       progress=not args.no_progress)
    gold_dir = write_run(g, out)
    t = lock.tally
    diffs = compare_runs(rtl_dir, gold_dir)
    print(f"cosim {args.arena}, {r.model_seconds:.0f} model s, seed {args.seed}, "
          f"P = {args.lanes}: "
          f"{t.ticks} ticks compared (motor, cycles/tick; {t.replayed_steps} steps with "
          f"growth replayed per tick), {t.state_compares} full-state comparisons; "
          f"mismatches: motor {t.motor_mismatches}, cycles {t.cycle_mismatches}, "
          f"state {t.state_mismatches}; run files {'identical' if not diffs else diffs}")
    print(f"  wall {r.wall_seconds:.1f} s: RTL {t.seconds['rtl']:.1f} s, golden "
          f"{t.seconds['golden']:.1f} s, compare {t.seconds['compare']:.1f} s, sensing "
          f"{r.timing_s['sensing']:.1f} s, physics {r.timing_s['physics']:.1f} s; "
          f"{lock.rtl.cycles:,} RTL clock cycles")
    for e in t.errors:
        print("  " + e)
    return 1 if (t.mismatches or diffs or t.ticks == 0) else 0


if __name__ == "__main__":
    sys.exit(main())
