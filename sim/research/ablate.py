"""`make ablate`: each departure from the paper removed alone from the defaults, measured.

The base is the defaults without the safety limiter (no headline figure may depend on it); each
restorable row of `sim.research.departures.DEPARTURES` but the limiter's (which the base already
removes) is restored alone, and every setting runs `make experiments`' sequence (exp1, exp2
continuing exp1's network, exp3) at the validation seeds 5-9, golden backend. Each setting's
runs go to ``<out>/<label>/`` as `make evaluate` writes them (a seed already finished there under
the same setting is read, not run again, so an interrupted ablation resumes and shares the base
with ``make evaluate LIMITER=0``). Every (setting, seed) run is queued in one pool of ``--jobs``
processes, in the table's order. The table (``departures.md``: the paper's value, ours, median
and worst in band per experiment, collisions) and its figures (``ablate.json``, ``in_band.png``)
go to ``--table-dir``, rewritten after each run, so a partial ablation has the rows it measured
(a row of fewer seeds says which, and its change is from the base on the same seeds).

    python -m sim.research.ablate                        # every row, seeds 5-9, 1500 s
    python -m sim.research.ablate --only isi --only epoch --jobs 2
"""

from __future__ import annotations

import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from tqdm import tqdm

from sim import cli
from sim.research.departures import DEPARTURES, Setting, departure, restore
from sim.research.evaluate import _run_seed, _stored, label, sweep_options
from sim.research.report import report, run_rows, strip_plot
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S

__all__ = ["settings", "markdown", "main"]

BASE = "defaults"
SPEEDS = (FORWARD_SPEED_M_S, TURN_RATE_RAD_S)


def settings(only: list[str] | None = None) -> dict[str, Setting]:
    """The base (defaults, no limiter) and each restorable departure restored alone on it, by
    row name; ``only``: those rows (and the base). An unknown or unrestorable name raises."""
    base = Setting(limiter=False)
    names = [d.name for d in DEPARTURES if d.restorable and d.name != "limiter"]
    if only:
        for n in only:
            d = departure(n)
            if not d.restorable or n == "limiter":
                raise ValueError(f"departure {n!r} has no ablation of its own: "
                                 + ("the base runs without the limiter" if n == "limiter"
                                    else d.ours))
        names = [n for n in dict.fromkeys(only)]       # in the order asked
    return {BASE: base, **{n: restore(base, n) for n in names}}


def _cells(rep: dict | None, base: dict | None, n_seeds: int) -> list[str]:
    """Median / worst in band and collisions of exp1, exp2, exp3 (the median's change from the
    base on the same seeds in brackets); a row of fewer than ``n_seeds`` seeds says which."""
    if rep is None:
        return ["not measured"] * 3
    seeds = rep["experiments"]["exp1"]["all"]["seeds"]
    partial = f" (seeds {','.join(map(str, seeds))} only)" if len(seeds) < n_seeds else ""
    cells = []
    for arena in ("exp1", "exp2", "exp3"):
        f = rep["experiments"][arena]["all"]
        text = f"{f['median_in_band']:.1%} / {f['worst_in_band']:.1%}"
        if base is not None and base is not rep:
            delta = f["median_in_band"] - base["experiments"][arena]["all"]["median_in_band"]
            text += f" ({100 * delta:+.1f})"
        text += f", {f['collisions']} coll."
        if arena == "exp3":
            text += f", {f['escaped']}/{f['regions']} left"
        cells.append(text + partial)
    return cells


def markdown(reports: dict[str, dict | None], *, seeds: list[int], duration_s: float,
             bases: dict[str, dict] | None = None) -> str:
    """The ablation table: a row per departure (with the base first), the measured figures
    where ``reports`` has them; ``bases``: by row, the base's report on that row's seeds
    (default the base's report)."""
    base = reports.get(BASE)
    bases = bases or {}
    lines = [f"Golden backend, {duration_s:g} s per run, seeds {','.join(map(str, seeds))}, no "
             "safety limiter; each cell: median / worst in band over the last 500 s (the "
             "median's change from the base, points), collisions summed over the seeds, and for "
             "exp3 the cul-de-sacs left.", "",
             "| departure | paper | where | ours | restored by | exp1 | exp2 | exp3 |",
             "|---|---|---|---|---|---|---|---|",
             "| (base: the defaults, `LIMITER=0`) | | | | | "
             + " | ".join(_cells(base, base, len(seeds))) + " |"]
    for d in DEPARTURES:
        if d.name == "limiter":
            cells = ["the base runs without it"] * 3
        elif not d.restorable:
            cells = ["no setting restores it"] * 3
        else:
            cells = _cells(reports.get(d.name), bases.get(d.name, base), len(seeds))
        lines.append(f"| {d.name} | {d.paper} | {d.section} | {d.ours} | "
                     f"{'`' + d.overrides() + '`' if d.restorable else '-'} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write(results: dict[str, dict[int, dict]], seeds: list[int], args) -> str:
    """departures.md, ablate.json and in_band.png of the runs so far; the table."""
    reports = {n: report(run_rows({s: r[s] for s in seeds if s in r}))
               for n, r in results.items() if r}
    base = results[BASE]
    bases = {n: report(run_rows({s: base[s] for s in r if s in base}))
             for n, r in results.items() if r and n != BASE and any(s in base for s in r)}
    table = markdown(reports, seeds=seeds, duration_s=args.duration, bases=bases)
    (args.table_dir / "departures.md").write_text(table)
    (args.table_dir / "ablate.json").write_text(json.dumps(
        {"seeds": seeds, "duration_s": args.duration, "reports": reports}, indent=2) + "\n")
    if reports:
        strip_plot(reports, args.table_dir / "in_band.png",
                   title=f"each departure restored alone (seeds {','.join(map(str, seeds))}, "
                         "no limiter)")
    return table


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.ablate", description=__doc__.splitlines()[0])
    p.add_argument("--only", action="append", default=[], metavar="DEPARTURE",
                   help="ablate only this departure (repeatable; the base always runs)")
    sweep_options(p, table_dir="out/ablate",
                  out_help="the settings' runs, one folder each (default out/evaluate)")
    args = p.parse_args(argv)
    todo = p.parsed("--only", settings, args.only)
    seeds = args.seeds
    # every (setting, seed) run in one pool, in the table's order, so that no process idles
    # between settings; the table is rewritten as each run ends
    results: dict[str, dict[int, dict]] = {name: {} for name in todo}
    tasks = []
    for name, setting in todo.items():
        out = args.out / label(setting)
        for seed in seeds:
            a = (setting.params, seed, args.duration, setting.front_offset_m, SPEEDS,
                 setting.limiter, out, setting.noise_scale)
            found = _stored(*a)
            if found is not None:
                results[name][seed] = found
            else:
                tasks.append((name, seed, a))
    table = _write(results, seeds, args)
    jobs = args.jobs or os.cpu_count() or 1
    bar = tqdm(total=len(tasks), desc="runs of 3 experiments", unit="seed",
               disable=args.no_progress)
    if jobs == 1:
        for name, seed, a in tasks:
            results[name][seed] = _run_seed(*a)[1]
            table = _write(results, seeds, args)
            bar.update()
    elif tasks:
        with ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(_run_seed, *a): (name, seed) for name, seed, a in tasks}
            for f in as_completed(futures):
                name, seed = futures[f]
                results[name][seed] = f.result()[1]
                table = _write(results, seeds, args)
                bar.update()
    bar.close()
    print(table, end="")
    print(f"{args.table_dir / 'departures.md'}, {args.table_dir / 'in_band.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
