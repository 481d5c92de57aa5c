"""Where a run's wall time goes: ``python -m sim.benchmarks.wall_time`` (``make bench-sim``).

Part 1 times the simulator's own per-step work on poses along a circle in the arena: the
compiled sensing (`sim.world.scan._scan`: laser 361 beams, 16 sonars x 5 cone rays, noise, region
minima, closest sonar) and the limiter's compiled decision (`sim.world.limiter._decide`) called
from compiled code as the compiled step (`sim.step`) calls them (the fastest of five passes over
the poses), the noise drawn as the loop draws it (`Scanner.next_row`), the same through their
Python interfaces (`Scanner.read`, `Limiter.apply`) and the numpy reference
(`sim.world.sensors.Sensors.read`), the exact body clearance and one pymunk step, and projects
them to a run of ``--duration`` model seconds. Part 2 runs that experiment with each controller backend asked for (by default golden, then
float) and splits its wall time into the compiled step (sensing, controller and limiter in one
call; for a backend outside `sim.step` the three apart), physics and the rest (clearance, the
probe, bookkeeping).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from model.frame import Move
from model.jit import cached_njit
from sim.world import pioneer
from sim.world.arena import load_arena
from sim.world.clearance import box_clearance
from sim.world.limiter import Limiter, _decide
from sim.loop import controller_for, run_experiment, sensor_rng
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S
from sim.world.scan import NOISE_BLOCK_STEPS, Scanner, _scan
from sim.world.sensors import Sensors
from sim.world.physics import World

TARGET_S = 10.0        # wall seconds for a 1500 s golden run (150x real time)
SENSING_TARGET_US = 15.0   # sensing and limiter together, per 10-ms step


def _per_call_us(fn, poses) -> float:
    for pose in poses:            # a first pass: whatever compiles on first use is not timed
        fn(pose)
    start = time.perf_counter()
    for pose in poses:
        fn(pose)
    return (time.perf_counter() - start) / len(poses) * 1e6


@cached_njit("bench-scan")
def _scan_all(poses, rows, scan):
    """`_scan` at every pose, from compiled code as `sim.step` calls it."""
    for i in range(poses.shape[0]):
        _scan(poses[i, 0], poses[i, 1], poses[i, 2], rows[i], *scan)


@cached_njit("bench-decide")
def _decide_all(laser, sonar, move, limit):
    """`_decide` on every recorded reading, from compiled code as `sim.step` calls it."""
    for i in range(laser.shape[0]):
        _decide(move, laser[i], sonar[i], *limit)


def _best_us(fn, n: int, repeats: int = 5) -> float:
    """Microseconds per item of ``fn()`` doing ``n`` items: the fastest of ``repeats`` timed
    calls after an untimed one (compiling, or loading from build/numba)."""
    fn()
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best / n * 1e6


def sim_steps(arena_name: str, n: int) -> dict[str, float]:
    """Microseconds per step of each part of the simulator's work, over ``n`` poses."""
    arena = load_arena(arena_name)
    x_min, y_min, x_max, y_max = arena.bounds()
    phase = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pose_rows = np.column_stack([
        (x_min + x_max) / 2 + 0.3 * (x_max - x_min) * np.cos(phase),
        (y_min + y_max) / 2 + 0.3 * (y_max - y_min) * np.sin(phase), phase + np.pi / 2])
    poses = [tuple(map(float, p)) for p in pose_rows]
    sensors, walls = Sensors(), arena.walls
    scanner, rng = Scanner(sensors, walls, sensor_rng(0)), sensor_rng(0)
    readings = [scanner.read(p) for p in poses]
    limiter = Limiter(forward_speed=FORWARD_SPEED_M_S, turn_rate=TURN_RATE_RAD_S)
    decide_args, turn = limiter.compiled(), int(Move.FORWARD | Move.LEFT)
    rows = np.arange(n) % NOISE_BLOCK_STEPS
    laser = np.array([r.laser for r in readings])
    sonar = np.array([r.sonar for r in readings])
    world = World(arena)

    def physics(pose):
        world.robot.drive(Move.LEFT)
        world.step(0.01)

    def noise():
        for _ in range(n):
            scanner.next_row()

    rays = pioneer.LASER_BEAMS + pioneer.SONAR_POSES.shape[0] * sensors.sonar.rays_per_cone
    return {"rays": rays, "walls": len(walls),
            "scan_us": _best_us(lambda: _scan_all(pose_rows, rows, scanner.arguments), n),
            "noise_us": _best_us(noise, n),
            "read_us": _per_call_us(scanner.read, poses),
            "reference_us": _per_call_us(lambda p: sensors.read(walls, p, rng), poses),
            "limiter_us": _best_us(lambda: _decide_all(laser, sonar, turn, decide_args), n),
            "apply_us": _per_call_us(
                lambda r: limiter.apply(Move.FORWARD | Move.LEFT, r.laser, r.sonar), readings),
            "clearance_us": _per_call_us(lambda p: box_clearance(walls, p), poses),
            "physics_us": _per_call_us(physics, poses)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.benchmarks.wall_time",
                                description=__doc__.splitlines()[0])
    p.add_argument("--arena", default="exp1")
    p.add_argument("--backend", action="append",
                   help="controller backend of the full run (repeatable; default golden, float)")
    p.add_argument("--duration", type=float, default=1500.0, help="model seconds of the full run")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--poses", type=int, default=20000, help="poses for the per-step timings")
    args = p.parse_args(argv)

    t = sim_steps(args.arena, args.poses)
    steps = int(round(args.duration * 100))
    print(f"simulator, {args.arena} ({t['walls']} wall segments, {t['rays']} rays per step), "
          f"per 10 ms step:")
    sensing = t["scan_us"] + t["noise_us"]
    print(f"  sensing    {sensing:7.1f} us   (the compiled cast {t['scan_us']:.1f} us + drawing "
          f"the noise {t['noise_us']:.1f} us; through Scanner.read {t['read_us']:.1f} us, the "
          f"numpy reference {t['reference_us']:.1f} us)")
    print(f"  limiter    {t['limiter_us']:7.1f} us   (compiled; through Limiter.apply "
          f"{t['apply_us']:.1f} us)")
    both = sensing + t["limiter_us"]
    print(f"  => sensing + limiter {both:.1f} us, "
          f"{'within' if both <= SENSING_TARGET_US else 'OVER'} the {SENSING_TARGET_US:.0f} us "
          f"target")
    print(f"  clearance  {t['clearance_us']:7.1f} us   (exact; the loop skips most steps)")
    print(f"  physics    {t['physics_us']:7.1f} us   (drive + pymunk step)")
    sim_us = sensing + t["limiter_us"] + t["physics_us"]
    print(f"  => {1e6 / sim_us:,.0f} steps/s without controller; {steps} steps "
          f"({args.duration:.0f} model s) ~ {steps * sim_us * 1e-6:.1f} s")

    for backend in args.backend or ["golden", "float"]:
        try:
            controller = controller_for(backend, seed=args.seed)
        except RuntimeError as err:
            print(f"full run, {backend}: not measured, {err}")
            continue
        # a 1-s run first: compiling the step, or loading it from build/numba, is not timed
        run_experiment(args.arena, controller_for(backend, seed=args.seed), duration_s=1.0,
                       seed=args.seed)
        r = run_experiment(args.arena, controller, duration_s=args.duration, seed=args.seed,
                           progress=True)
        verdict = ""
        if args.duration == 1500 and backend == "golden":
            verdict = "within" if r.wall_seconds <= TARGET_S else "OVER"
            verdict = f" ({verdict} the {TARGET_S:.0f} s target)"
        print(f"full run, {args.arena} with the {backend} controller, "
              f"{r.model_seconds:.0f} model s: {r.wall_seconds:.1f} s wall, "
              f"{r.model_seconds / r.wall_seconds:.0f}x real time{verdict}")
        for part, seconds in r.timing_s.items():
            print(f"  {part:10s} {seconds:7.1f} s  {seconds / r.wall_seconds:6.1%}  "
                  f"{seconds / r.steps * 1e6:7.1f} us/step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
