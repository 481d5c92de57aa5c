"""`make evaluate`: judge a parameter change on `make experiments`' sequence at several seeds.

A learned run moves by up to 40 points between seeds at the same setting (docs/learning.md), so
one run says little about a change. This runs the golden model through exp1, exp2 (continuing
exp1's network) and exp3 at each seed, in parallel over seeds, and prints, per run, the time in
band over the last 500 s, the collisions and how many completed layer-4 neurons learned the
wanted movement (`sim.wanted`); then the means over all runs. Each run's files go to
``out/evaluate/<label>/seed<n>/``, the figures to ``out/evaluate/<label>/evaluate.json``.

    python -m sim.evaluate                                   # the defaults
    python -m sim.evaluate --set learning.relearn_after_ms=0 --set activity.decay_shift=7
    python -m sim.evaluate --paper-protocol --set synapse.layer4.ase_na=2.5 --front-offset 0.192
    python -m sim.evaluate --forward-speed 0.1 --turn-rate 0.15 --set learning.epoch_ms=2000

``--set section.field=value`` changes one field of `model.params.ControllerParams` (``activity``,
``learning``, ``neuron``, ``receptors``, ``motor``; ``synapse.<class>.<field>`` for a synapse
class); the value is read as JSON (``7``, ``0.5``, ``true``, ``null``) and checked by the
parameter classes themselves.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import fields, replace
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from model.params import DEFAULT, ControllerParams, paper_protocol
from sim import cli
from sim.experiments import run_all
from sim.laser import FRONT_OFFSET_M, Laser
from sim.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S
from sim.sensors import Sensors

__all__ = ["override", "evaluate", "main", "SEEDS"]

SEEDS = "0,1,2,3,4,5,6,7,8,9"   # 0-4: the seeds a setting is tuned on; 5-9: judged on


def override(params: ControllerParams, assignment: str) -> ControllerParams:
    """``params`` with one ``section.field=value`` (or ``synapse.<class>.<field>=value``)
    changed; anything that does not name a field, or a value its class refuses, raises
    ValueError naming it."""
    key, eq, text = assignment.partition("=")
    if not eq or not key:
        raise ValueError(f"expected section.field=value, not {assignment!r}")
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        raise ValueError(f"{key}: the value {text!r} is not JSON (7, 0.5, true, null)") from None
    path = key.split(".")
    if path[0] == "synapse":
        if len(path) != 3:
            raise ValueError(f"expected synapse.<class>.<field>=value, not {assignment!r}")
        try:
            cls = params.synapse(path[1])
        except KeyError as e:
            raise ValueError(e.args[0]) from None
        _check_field(cls, path[2], key)
        return params.with_synapse(path[1], **{path[2]: value})
    sections = {f.name for f in fields(params) if f.name != "synapses"}
    if len(path) != 2 or path[0] not in sections:
        raise ValueError(f"{key!r} does not name a parameter: expected one of "
                         f"{sorted(sections)} and a field, or synapse.<class>.<field>")
    section = getattr(params, path[0])
    _check_field(section, path[1], key)
    return replace(params, **{path[0]: replace(section, **{path[1]: value})})


def _check_field(obj, name: str, key: str) -> None:
    names = [f.name for f in fields(obj)]
    if name not in names:
        raise ValueError(f"{key!r}: {type(obj).__name__} has no field {name!r}; known: {names}")


def _run_seed(params: ControllerParams, seed: int, duration_s: float, front_offset_m: float,
              speeds: tuple[float, float], limiter: bool, out: Path) -> tuple[int, dict]:
    sensors = Sensors(laser=Laser(front_offset_m=front_offset_m))
    return seed, run_all("golden", duration_s, seed, out / f"seed{seed}", progress=False,
                         params=params, sensors=sensors, forward_speed=speeds[0],
                         turn_rate=speeds[1], limiter=limiter, animate=False)


def evaluate(params: ControllerParams, *, seeds: list[int], duration_s: float = 1500.0,
             front_offset_m: float = FRONT_OFFSET_M, forward_speed: float = FORWARD_SPEED_M_S,
             turn_rate: float = TURN_RATE_RAD_S, limiter: bool = True, jobs: int | None = None,
             out: Path,
             progress: bool = True) -> dict[int, dict[str, dict]]:
    """Each seed's summaries by experiment (`sim.experiments.run_all`, golden backend, the robot
    at ``forward_speed`` m/s and ``turn_rate`` rad/s, the safety limiter on unless ``limiter``
    is False); ``jobs`` seeds at a time, each in its own process (None: one per core; 1: in
    this one)."""
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct and at least one, not {seeds!r}")
    if jobs is None:
        jobs = os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, not {jobs!r}")
    speeds = (forward_speed, turn_rate)
    args = [(params, s, duration_s, front_offset_m, speeds, limiter, out) for s in seeds]
    bar = tqdm(total=len(seeds), desc="seeds", unit="seed", disable=not progress)
    results = {}
    if jobs == 1:
        for a in args:
            seed, r = _run_seed(*a)
            results[seed] = r
            bar.update()
    else:
        with ProcessPoolExecutor(min(jobs, len(seeds)), mp_context=get_context("spawn")) as pool:
            for f in as_completed([pool.submit(_run_seed, *a) for a in args]):
                seed, r = f.result()
                results[seed] = r
                bar.update()
    bar.close()
    return {s: results[s] for s in seeds}


def figures(results: dict[int, dict[str, dict]]) -> dict:
    """Per run and over all runs: in band over the last 500 s, collisions, steps the limiter
    vetoed, learned as wanted."""
    runs = [{"seed": seed, "arena": name,
             "in_band_last_500s": s["in_band_fraction_last_500s"],
             "collisions": s["collisions"],
             "vetoed_steps": s["limiter"]["vetoed_steps"],
             "vetoed_steps_last_500s": s["limiter"]["vetoed_steps_last_500s"],
             "as_wanted": s["learned_as_wanted"]["as_wanted"],
             "completed": s["learned_as_wanted"]["completed"],
             "escaped": [k for k, v in s["regions"].items() if v["escaped"]],
             "regions": sorted(s["regions"])}
            for seed, by_name in results.items() for name, s in by_name.items()]
    n = len(runs)
    return {"runs": runs,
            "mean_in_band_last_500s": sum(r["in_band_last_500s"] for r in runs) / n,
            "collisions": sum(r["collisions"] for r in runs),
            "vetoed_steps": sum(r["vetoed_steps"] for r in runs),
            "vetoed_steps_last_500s": sum(r["vetoed_steps_last_500s"] for r in runs),
            "as_wanted": sum(r["as_wanted"] for r in runs),
            "completed": sum(r["completed"] for r in runs),
            "escaped": sum(len(r["escaped"]) for r in runs),
            "regions": sum(len(r["regions"]) for r in runs)}


def _label(sets: list[str], paper: bool, front_offset_m: float, limiter: bool,
           speeds: tuple[float, float] = (FORWARD_SPEED_M_S, TURN_RATE_RAD_S)) -> str:
    parts = (["paper"] if paper else []) + sets + ([f"front{front_offset_m:g}"]
                                                   if front_offset_m != FRONT_OFFSET_M else [])
    if speeds != (FORWARD_SPEED_M_S, TURN_RATE_RAD_S):
        parts.append(f"speeds{speeds[0]:g},{speeds[1]:g}")
    if not limiter:
        parts.append("nolimiter")
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", ",".join(parts)) or "defaults"


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.evaluate",
                                description=__doc__.splitlines()[0])
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="change one parameter (repeatable)")
    p.add_argument("--paper-protocol", action="store_true",
                   help="start from model.params.paper_protocol() (every protocol variant off)")
    p.add_argument("--seeds", default=SEEDS,
                   help=f"comma-separated (default {SEEDS}: 0-4 tune, 5-9 validate)")
    p.add_argument("--duration", type=cli.duration, default=1500.0, help="model s per run")
    p.add_argument("--front-offset", type=cli.finite, default=FRONT_OFFSET_M,
                   help=f"m (sim.laser; default {FRONT_OFFSET_M})")
    p.add_argument("--forward-speed", type=cli.finite, default=FORWARD_SPEED_M_S,
                   help=f"m/s (default {FORWARD_SPEED_M_S})")
    p.add_argument("--turn-rate", type=cli.finite, default=TURN_RATE_RAD_S,
                   help=f"rad/s (default {TURN_RATE_RAD_S})")
    p.add_argument("--no-limiter", action="store_true",
                   help="drive the controller's command as it is (no sim.limiter)")
    p.add_argument("--jobs", type=cli.positive_int, default=None,
                   help="seeds run at once, each in its own process (default: one per core)")
    p.add_argument("--out", type=cli.writable_dir, default="out/evaluate")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    params = paper_protocol() if args.paper_protocol else DEFAULT
    try:
        for assignment in args.set:
            params = override(params, assignment)
    except ValueError as e:
        p.error(f"--set: {e}")
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        p.error(f"--seeds: expected comma-separated integers, not {args.seeds!r}")
    speeds = (args.forward_speed, args.turn_rate)
    label = _label(args.set, args.paper_protocol, args.front_offset, not args.no_limiter, speeds)
    out = args.out / label
    started = time.perf_counter()
    results = evaluate(params, seeds=seeds, duration_s=args.duration,
                       front_offset_m=args.front_offset, forward_speed=speeds[0],
                       turn_rate=speeds[1], limiter=not args.no_limiter, jobs=args.jobs, out=out,
                       progress=not args.no_progress)
    wall_s = time.perf_counter() - started
    fig = figures(results)
    out.mkdir(parents=True, exist_ok=True)
    (out / "evaluate.json").write_text(json.dumps({"label": label, "sets": args.set,
                                                   "paper_protocol": args.paper_protocol,
                                                   "duration_s": args.duration,
                                                   "front_offset_m": args.front_offset,
                                                   "forward_speed_m_s": speeds[0],
                                                   "turn_rate_rad_s": speeds[1],
                                                   "limiter": not args.no_limiter,
                                                   "wall_seconds": wall_s, **fig}, indent=2) + "\n")
    print(f"{label}: golden, {args.duration:g} s per run; in band over the last 500 s, "
          "collisions, completed layer-4 neurons that learned the wanted movement")
    print("seed  " + "".join(f"{e:<22s}" for e in results[seeds[0]]))
    for seed in seeds:
        cells = [r for r in fig["runs"] if r["seed"] == seed]
        print(f"{seed:<6d}" + "".join(
            f"{r['in_band_last_500s']:6.1%}, {r['collisions']:3d}, {r['as_wanted']:2d}/"
            f"{r['completed']:<2d}     " for r in cells))
    print(f"mean in band {fig['mean_in_band_last_500s']:.1%} over {len(fig['runs'])} runs; "
          f"{fig['collisions']} collisions; {fig['vetoed_steps']} steps vetoed by the limiter "
          f"({fig['vetoed_steps_last_500s']} in the last 500 s); "
          f"{fig['as_wanted']} of {fig['completed']} as wanted; "
          f"{fig['escaped']} of {fig['regions']} cul-de-sacs left; {out / 'evaluate.json'}")
    print(f"{len(fig['runs'])} runs of {args.duration:g} model s in {wall_s:.0f} s wall "
          f"({args.jobs or os.cpu_count()} processes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
