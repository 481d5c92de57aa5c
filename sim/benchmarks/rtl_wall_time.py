"""Where an RTL-in-the-loop run's wall time goes: ``python -m sim.benchmarks.rtl_wall_time``.

Builds (or reuses; ``--rebuild`` forces it) the Verilated controller library, runs the experiment
with backend "rtl" and splits the wall time into the Verilated model (time inside the C harness:
clocking, eval, the per-tick episode readback), the controller's Python side (ctypes calls,
frame encoding, the ASE-log bookkeeping), sensing, physics and the rest. Also prints the clock
cycles simulated, cycles per tick and the process CPU time (the machine is shared: wall time
above CPU time is time spent waiting for a core).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import replace

from hdl.verilated.build import BUILD_ROOT, DEFAULT_DESIGN, build_library
from hdl.verilated.rtl import RtlController
from sim.loop import run_experiment

TARGET_S = 150.0   # wall seconds for a 1500 s exp1 run (10x real time) on a quiet machine


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.benchmarks.rtl_wall_time",
                                description=__doc__.splitlines()[0])
    p.add_argument("--arena", default="exp1")
    p.add_argument("--duration", type=float, default=1500.0, help="model seconds")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rebuild", action="store_true", help="rebuild the library (time the build)")
    p.add_argument("--progress", action="store_true")
    args = p.parse_args(argv)
    design = replace(DEFAULT_DESIGN, seed=args.seed)
    if args.rebuild:
        lib = build_library(design=design)
        shutil.rmtree(BUILD_ROOT / lib.digest)
    lib = build_library(design=design)
    print(f"library {lib.path}: {'built' if lib.built else 'cached'} in {lib.build_seconds:.1f} s "
          f"({'verilate, compile, link' if lib.built else 'the Verilog and the library found'})")
    ctl = RtlController(design=design)
    cpu0 = time.process_time()
    r = run_experiment(args.arena, ctl, duration_s=args.duration, seed=args.seed,
                       progress=args.progress)
    cpu = time.process_time() - cpu0
    wall = r.wall_seconds
    verdict = ""
    if args.duration == 1500 and args.arena == "exp1":
        verdict = f" ({'within' if wall <= TARGET_S else 'OVER'} the {TARGET_S:.0f} s target)"
    ticks, cycles = ctl.ticks, ctl.cycles
    print(f"{args.arena}, rtl backend at P = {ctl.lanes} lanes, {r.model_seconds:.0f} model s "
          f"({ticks} ticks): {wall:.1f} s wall, {r.model_seconds / wall:.1f}x real time{verdict}, "
          f"{cpu:.1f} s CPU")
    parts = {"verilated model": ctl.harness_seconds,
             "controller, Python": r.timing_s["controller"] - ctl.harness_seconds,
             "sensing": r.timing_s["sensing"], "physics": r.timing_s["physics"],
             "other": r.timing_s["other"]}
    for name, s in parts.items():
        print(f"  {name:20s} {s:7.1f} s  {s / wall:6.1%}")
    print(f"  {cycles:,} clock cycles, {cycles / ticks:.1f} per tick; "
          f"{cycles / ctl.harness_seconds / 1e6:.2f} M cycles/s, "
          f"{ctl.harness_seconds / cycles * 1e9:.0f} ns per cycle in the harness")
    return 0


if __name__ == "__main__":
    sys.exit(main())
