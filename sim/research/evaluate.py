"""`make evaluate`: judge a parameter change on `make experiments`' sequence at several seeds.

A learned run moves by tens of points between seeds at the same setting (docs/learning.md), so
one run says little about a change. This runs the golden model (``--backend``: or the float
reference, or a rule-based reference of `sim.backends.oracle`) through exp1, exp2 (continuing
exp1's network) and exp3 at each seed, in parallel over seeds, and prints, per run, the time in
band over the last 500 s, the collisions and how many completed layer-4 neurons learned the
wanted movement (`sim.wanted`); then the means over all runs, and per experiment the median,
the worst and the runs at or above 95 %, over all seeds and split into the tuning seeds 0-4 and
the validation seeds 5-9 (`sim.research.report`). Each run's files go to
``out/evaluate/<label>/seed<n>/``, the figures to ``out/evaluate/<label>/evaluate.json`` and
``report.json``, a strip plot of in band per experiment to ``in_band.png`` and a timeline of
every run (where it left the band, its passes round the wall's end, its stalls:
`sim.research.timeline`) to ``timeline.png``.

    python -m sim.research.evaluate                                   # the defaults
    python -m sim.research.evaluate --set learning.relearn_after_ms=0 --set activity.decay_shift=7
    python -m sim.research.evaluate --paper-protocol --set synapse.layer4.ase_na=2.5 --front-offset 0.192
    python -m sim.research.evaluate --forward-speed 0.1 --turn-rate 0.15 --set learning.epoch_ms=2000
    python -m sim.research.evaluate --protocol paper                  # the paper's version
    python -m sim.research.evaluate --restore epoch --no-limiter --noise 3
    python -m sim.research.evaluate --backend oracle-l4 --no-limiter   # layer 4's perception allows

``--protocol paper`` restores every departure of `sim.research.departures` from a value the paper
states, ``--restore NAME`` one of them; ``--set`` and an explicit ``--front-offset`` apply on top.

``--set section.field=value`` changes one field of `model.params.ControllerParams` (``activity``,
``learning``, ``neuron``, ``receptors``, ``motor``; ``synapse.<class>.<field>`` for a synapse
class); the value is read as JSON (``7``, ``0.5``, ``true``, ``null``) and checked by the
parameter classes themselves.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from model.params import ControllerParams
from sim import cli
from sim.backends.oracle import REFERENCES
from sim.metrics import STALL_RADIUS_M, STALL_S, is_stall
from sim.research.departures import (DEPARTURES, PROTOCOLS, Setting, departure, noisy_sensors,
                                     override, setting_for)
from sim.research.experiments import run_all
from sim.research.report import VALIDATION_SEEDS, report, run_rows, strip_plot, table
from sim.research.timeline import runs, timeline_plot
from sim.world.laser import FRONT_OF_BODY_M, FRONT_OFFSET_M
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S

__all__ = ["override", "evaluate", "evaluate_setting", "figures", "kept_regions", "main", "SEEDS",
           "BACKENDS"]

EXPERIMENTS = ("exp1", "exp2", "exp3")

BACKENDS = ("golden", "float") + REFERENCES   # what `evaluate` runs; the RTL's equality is cosim's
SEEDS = "0,1,2,3,4,5,6,7,8,9"   # 0-4: the seeds a setting is tuned on; 5-9: judged on


def _key(params: ControllerParams, duration_s: float, front_offset_m: float,
         speeds: tuple[float, float], limiter: bool, noise_scale: float, backend: str) -> str:
    """What a seed's runs depend on but the seed, as a digest."""
    text = repr((params, float(duration_s), float(front_offset_m), tuple(map(float, speeds)),
                 bool(limiter), float(noise_scale), backend))
    return hashlib.sha256(text.encode()).hexdigest()


# the summary fields `figures` and `sim.research.report.run_rows` read
_READ = ("in_band_fraction_last_500s", "out_of_band_last_500s",
         "in_band_fraction_last_500s_all_round", "collisions", "limiter", "learned_as_wanted",
         "regions")


def _stored(params: ControllerParams, seed: int, duration_s: float, front_offset_m: float,
            speeds: tuple[float, float], limiter: bool, out: Path,
            noise_scale: float = 1.0, backend: str = "golden") -> dict | None:
    """The summaries by experiment that `_run_seed` with these arguments left under ``out``, or
    None: runs of this seed under any other parameters, duration, offset, speeds, limiter,
    noise or backend (a changed default too), or whose summaries lack a field read here, are not
    reused."""
    key = _key(params, duration_s, front_offset_m, speeds, limiter, noise_scale, backend)
    try:
        if json.loads((out / f"seed{seed}" / "run.json").read_text()).get("key") != key:
            return None
    except (OSError, ValueError, AttributeError):
        return None
    found = {}
    for name in EXPERIMENTS:
        try:
            found[name] = json.loads(
                (out / f"seed{seed}" / f"{name}-{backend}" / "summary.json").read_text())
        except (OSError, ValueError):
            return None
        if not all(k in found[name] for k in _READ):     # written before a measure was added
            return None
    return found


def _run_seed(params: ControllerParams, seed: int, duration_s: float, front_offset_m: float,
              speeds: tuple[float, float], limiter: bool, out: Path,
              noise_scale: float = 1.0, backend: str = "golden") -> tuple[int, dict]:
    """The three experiments at one seed, under ``out/seed<n>/``; ``run.json`` there records
    what they ran under, for `_stored`."""
    sensors = noisy_sensors(front_offset_m=front_offset_m, noise_scale=noise_scale)
    runs = run_all(backend, duration_s, seed, out / f"seed{seed}", progress=False,
                   params=params, sensors=sensors, forward_speed=speeds[0],
                   turn_rate=speeds[1], limiter=limiter, animate=False)
    key = _key(params, duration_s, front_offset_m, speeds, limiter, noise_scale, backend)
    (out / f"seed{seed}" / "run.json").write_text(json.dumps({"key": key}) + "\n")
    return seed, runs


def evaluate(params: ControllerParams, *, seeds: list[int], duration_s: float = 1500.0,
             front_offset_m: float = FRONT_OFFSET_M, forward_speed: float = FORWARD_SPEED_M_S,
             turn_rate: float = TURN_RATE_RAD_S, limiter: bool = True, jobs: int | None = None,
             out: Path, noise_scale: float = 1.0, reuse: bool = False,
             progress: bool = True, backend: str = "golden") -> dict[int, dict[str, dict]]:
    """Each seed's summaries by experiment (`sim.research.experiments.run_all`, ``backend`` one of
    `BACKENDS`: the golden model, the float reference or a rule-based reference; the
    robot at ``forward_speed`` m/s and ``turn_rate`` rad/s, the safety limiter on unless ``limiter``
    is False, the sensor noise ``noise_scale`` times the simulator's); ``jobs`` seeds at a time,
    each in its own process (None: one per core; 1: in this one). ``reuse``: a seed whose
    three runs under these same arguments are already under ``out`` is read, not run again."""
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct and at least one, not {seeds!r}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    if jobs is None:
        jobs = os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, not {jobs!r}")
    noisy_sensors(noise_scale=noise_scale)            # refuses a bad scale before any run
    speeds = (forward_speed, turn_rate)
    results = {}
    args = [(params, s, duration_s, front_offset_m, speeds, limiter, out, noise_scale, backend)
            for s in seeds]
    if reuse:
        for a in args:
            found = _stored(*a)
            if found is not None:
                results[a[1]] = found
    args = [a for a in args if a[1] not in results]
    bar = tqdm(total=len(args), desc="seeds", unit="seed", disable=not progress or not args)
    if jobs == 1:
        for a in args:
            seed, r = _run_seed(*a)
            results[seed] = r
            bar.update()
    elif args:
        with ProcessPoolExecutor(min(jobs, len(args)), mp_context=get_context("spawn")) as pool:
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
             "out_of_band_last_500s": s["out_of_band_last_500s"],
             "collisions": s["collisions"],
             "vetoed_steps": s["limiter"]["vetoed_steps"],
             "vetoed_steps_last_500s": s["limiter"]["vetoed_steps_last_500s"],
             "as_wanted": s["learned_as_wanted"]["as_wanted"],
             "completed": s["learned_as_wanted"]["completed"],
             "escaped": [k for k, v in s["regions"].items() if v["escaped"]],
             "regions": sorted(s["regions"]),
             "visits_s": {k: v.get("visits_s") for k, v in s["regions"].items()},
             "model_seconds": s["model_seconds"]}
            for seed, by_name in results.items() for name, s in by_name.items()]
    n = len(runs)
    return {"runs": runs,
            "mean_in_band_last_500s": sum(r["in_band_last_500s"] for r in runs) / n,
            "mean_out_of_band_last_500s": {
                k: sum(r["out_of_band_last_500s"][k] for r in runs) / n
                for k in ("near", "far", "lost")},
            "collisions": sum(r["collisions"] for r in runs),
            "vetoed_steps": sum(r["vetoed_steps"] for r in runs),
            "vetoed_steps_last_500s": sum(r["vetoed_steps_last_500s"] for r in runs),
            "as_wanted": sum(r["as_wanted"] for r in runs),
            "completed": sum(r["completed"] for r in runs),
            "escaped": sum(len(r["escaped"]) for r in runs),
            "regions": sum(len(r["regions"]) for r in runs)}


def kept_regions(runs: list[dict]) -> str:
    """The regions entered and not left, each with the time it was entered and how long the
    robot had been inside when the run ended, beside how long the visits that did end lasted:
    a robot inside at the end is not necessarily stuck there. Empty if none (or if the runs'
    summaries predate visits)."""
    kept, done = [], []
    for r in runs:
        for name, visits in r["visits_s"].items():
            if not visits:
                continue
            done += [b - a for a, b in visits if b is not None]
            if name not in r["escaped"]:
                kept.append(f"{r['arena']} seed {r['seed']} {name} (entered at {visits[-1][0]:.0f}"
                            f" s, inside for the last {r['model_seconds'] - visits[-1][0]:.0f} s)")
    if not kept:
        return ""
    ended = (f"the visits that ended lasted {min(done):.0f}-{max(done):.0f} s" if done
             else "no visit ended")
    return ", ".join(kept) + f"; {ended}"


def evaluate_setting(setting: Setting, *, seeds: list[int], duration_s: float = 1500.0,
                     forward_speed: float = FORWARD_SPEED_M_S,
                     turn_rate: float = TURN_RATE_RAD_S, jobs: int | None = None, out: Path,
                     reuse: bool = False, progress: bool = True,
                     backend: str = "golden") -> dict[int, dict[str, dict]]:
    """`evaluate` of a `sim.research.departures.Setting` (its parameters, front offset, limiter,
    noise)."""
    return evaluate(setting.params, seeds=seeds, duration_s=duration_s,
                    front_offset_m=setting.front_offset_m, forward_speed=forward_speed,
                    turn_rate=turn_rate, limiter=setting.limiter, jobs=jobs, out=out,
                    noise_scale=setting.noise_scale, reuse=reuse, progress=progress,
                    backend=backend)


MAX_LABEL = 160   # characters of a label kept whole; a file system allows 255 per name


def label(setting: Setting, *, sets: tuple[str, ...] = (), protocol_name: str = "defaults",
          paper: bool = False,
          speeds: tuple[float, float] = (FORWARD_SPEED_M_S, TURN_RATE_RAD_S),
          backend: str = "golden") -> str:
    """The folder name of an evaluation: what differs from the defaults (the golden backend
    first), in the order the command line applies it."""
    parts = ([backend] if backend != "golden" else []) + (["paper"] if paper else []) + (
        [f"protocol={protocol_name}"] if protocol_name != "defaults" else
        [f"restore={n}" for n in setting.restored]) + list(sets)
    implied = next((departure(n).front_offset_m for n in setting.restored
                    if departure(n).front_offset_m is not None), FRONT_OFFSET_M)
    if setting.front_offset_m != implied:
        parts.append(f"front{setting.front_offset_m:g}")
    if speeds != (FORWARD_SPEED_M_S, TURN_RATE_RAD_S):
        parts.append(f"speeds{speeds[0]:g},{speeds[1]:g}")
    if setting.noise_scale != 1.0:
        parts.append(f"noise{setting.noise_scale:g}")
    if not setting.limiter and "limiter" not in setting.restored:
        parts.append("nolimiter")
    name = re.sub(r"[^A-Za-z0-9_.=-]+", "_", ",".join(parts)) or "defaults"
    if len(name) > MAX_LABEL:        # a folder name: the start and a digest of the whole
        digest = hashlib.sha256(name.encode()).hexdigest()[:12]
        name = f"{name[:MAX_LABEL - 13]}_{digest}"
    return name


def write_report(results: dict[int, dict[str, dict]], out: Path, *, title: str) -> dict:
    """``out/report.json`` and ``out/in_band.png`` (`sim.research.report`) of ``results``; the
    report."""
    rep = report(run_rows(results))
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps({"title": title, **rep}, indent=2) + "\n")
    strip_plot({title: rep}, out / "in_band.png", title=title)
    return rep



def sweep_options(p, *, table_dir: str, out_help: str | None = None) -> None:
    """The options `sim.research.ablate` and `sim.research.noise_sweep` share: validation seeds,
    duration, jobs, where the runs and the table go, progress."""
    p.add_argument("--seeds", type=cli.seed_list, default=",".join(map(str, VALIDATION_SEEDS)),
                   help="comma-separated (default the validation seeds 5-9)")
    p.add_argument("--duration", type=cli.duration, default=1500.0, help="model s per run")
    p.add_argument("--jobs", type=cli.positive_int, default=None,
                   help="seeds run at once, each in its own process (default: one per core)")
    p.add_argument("--out", type=cli.writable_dir, default="out/evaluate", help=out_help)
    p.add_argument("--table-dir", type=cli.writable_dir, default=table_dir)
    p.add_argument("--no-progress", action="store_true")

def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.evaluate",
                                description=__doc__.splitlines()[0])
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="change one parameter (repeatable; applied after --protocol/--restore)")
    p.add_argument("--protocol", default="defaults",
                   help=f"{' or '.join(PROTOCOLS)}: paper restores every departure of "
                        "sim.research.departures (default: defaults)")
    p.add_argument("--restore", action="append", default=[], metavar="DEPARTURE",
                   help="restore the paper's value of one departure (repeatable): "
                        + ", ".join(d.name for d in DEPARTURES if d.restorable))
    p.add_argument("--paper-protocol", action="store_true",
                   help="start from model.params.paper_protocol() (every protocol variant off)")
    p.add_argument("--seeds", type=cli.seed_list, default=SEEDS,
                   help=f"comma-separated (default {SEEDS}: 0-4 tune, 5-9 validate)")
    p.add_argument("--backend", default="golden", choices=BACKENDS,
                   help="golden (default), float, or a rule-based reference without learning "
                        "(sim.backends.oracle: what the movements and each layer's perception "
                        "allow)")
    p.add_argument("--duration", type=cli.duration, default=1500.0, help="model s per run")
    p.add_argument("--front-offset", type=cli.finite, default=None,
                   help=f"m (sim.world.laser; default {FRONT_OFFSET_M:g}; {FRONT_OF_BODY_M:.3f}: "
                        "from the front of the body)")
    p.add_argument("--forward-speed", type=cli.finite, default=FORWARD_SPEED_M_S,
                   help=f"m/s (default {FORWARD_SPEED_M_S})")
    p.add_argument("--turn-rate", type=cli.finite, default=TURN_RATE_RAD_S,
                   help=f"rad/s (default {TURN_RATE_RAD_S})")
    p.add_argument("--no-limiter", action="store_true",
                   help="drive the controller's command as it is (no sim.world.limiter)")
    p.add_argument("--noise", type=cli.non_negative, default=1.0,
                   help="scale of the simulator's sensor noise (default 1; 0: none)")
    p.add_argument("--jobs", type=cli.positive_int, default=None,
                   help="seeds run at once, each in its own process (default: one per core)")
    p.add_argument("--reuse", action="store_true",
                   help="read a seed's runs already in the output folder under the same setting")
    p.add_argument("--out", type=cli.writable_dir, default="out/evaluate")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    try:
        setting = setting_for(args.protocol, paper=args.paper_protocol, restored=args.restore)
    except ValueError as e:
        p.error(f"--{'restore' if args.protocol in PROTOCOLS else 'protocol'}: {e}")
    params = setting.params
    try:
        for assignment in args.set:
            params = override(params, assignment)
    except ValueError as e:
        p.error(f"--set: {e}")
    seeds = args.seeds
    setting = replace(setting, params=params, noise_scale=args.noise,
                      front_offset_m=(setting.front_offset_m if args.front_offset is None
                                      else args.front_offset),
                      limiter=setting.limiter and not args.no_limiter)
    try:
        setting.sensors()
    except ValueError as e:
        p.error(f"--front-offset: {e}")
    speeds = (args.forward_speed, args.turn_rate)
    name = label(setting, sets=tuple(args.set), protocol_name=args.protocol,
                 paper=args.paper_protocol, speeds=speeds, backend=args.backend)
    out = args.out / name
    started = time.perf_counter()
    results = evaluate_setting(setting, seeds=seeds, duration_s=args.duration,
                               forward_speed=speeds[0], turn_rate=speeds[1], jobs=args.jobs,
                               out=out, reuse=args.reuse, progress=not args.no_progress,
                               backend=args.backend)
    wall_s = time.perf_counter() - started
    fig = figures(results)
    out.mkdir(parents=True, exist_ok=True)
    (out / "evaluate.json").write_text(json.dumps({"label": name, "backend": args.backend,
                                                   "sets": args.set,
                                                   "protocol": args.protocol,
                                                   "restored": list(setting.restored),
                                                   "paper_protocol": args.paper_protocol,
                                                   "duration_s": args.duration,
                                                   "front_offset_m": setting.front_offset_m,
                                                   "forward_speed_m_s": speeds[0],
                                                   "turn_rate_rad_s": speeds[1],
                                                   "limiter": setting.limiter,
                                                   "noise_scale": setting.noise_scale,
                                                   "wall_seconds": wall_s, **fig}, indent=2) + "\n")
    title = f"{name}: {args.backend}, {args.duration:g} s per run"
    rep = write_report(results, out, title=title)
    if found := runs(out):
        timeline_plot(found, out / "timeline.png", title=title)
    print(f"{name}: {args.backend}, {args.duration:g} s per run; in band over the last 500 s, "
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
    away = fig["mean_out_of_band_last_500s"]
    print(f"out of band over the last 500 s (means): {away['near']:.1%} nearer, {away['far']:.1%} "
          f"farther, {away['lost']:.1%} with the wall lost (no wall within 2 m on the follow "
          "side)")
    if kept := kept_regions(fig["runs"]):
        print(f"cul-de-sacs not left: {kept}")
    stalls = [f"{r['arena']} seed {r['seed']} ({r['longest_stay_last_500s_s']:.0f} s, "
              f"{r['in_band_last_500s']:.1%} in band)" for r in rep["runs"]
              if is_stall(r["longest_stay_last_500s_s"])]
    print(f"stalls ({STALL_S:.0f} s or more within {STALL_RADIUS_M:g} m of one point in the last "
          f"500 s): {', '.join(stalls) or 'none'}")
    print(table(rep))
    print(f"{out / 'report.json'}, {out / 'in_band.png'}, {out / 'timeline.png'}")
    print(f"{len(fig['runs'])} runs of {args.duration:g} model s in {wall_s:.0f} s wall "
          f"({args.jobs or os.cpu_count()} processes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
