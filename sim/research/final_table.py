"""Each run's final learned table, driven without learning: ``python -m sim.research.final_table``.

For an evaluation of the golden model (`make evaluate`'s ``out/evaluate/<label>/``), it runs the
same sequence again at each seed (exp1, then exp2 on exp1's network) with the `oracle-l4`
reference (`sim.backends.oracle.PerceivedOracle`) driving that run's final learned table
(``summary.json``: the completed follow-side neurons' movements) instead of the wanted one, on
the follow side's layer-4 winners of a golden model grown along the way; a neuron not completed
in the learned run takes its wanted movement, and one with every connection cut continues the
command before it, as the network's latch does. The setting (parameters, front offset, speeds,
noise, duration) is the evaluation's (``evaluate.json``), without the limiter. Set beside the
learned runs, it separates what the learned table allows from what learning it costs: the
learned runs' band and collisions come from the table and from the learning on the way to it.
With ``--cells``, each run whose table keeps less than the target is run again once per cell of
its table that differs from the wanted one, that cell alone replaced by its wanted movement:
which cells the band is lost in. The figures go to ``<evaluation>/final_table.json``.

    python -m sim.research.final_table out/evaluate/nolimiter [--seeds 0,1,2] [--jobs 2] [--cells]
"""

from __future__ import annotations

import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

from model.frame import Move, Side
from sim import cli
from sim.research.departures import Setting, override, setting_for
from sim.research.report import TARGET

__all__ = ["table_of", "setting_of", "main"]

ARENAS = ("exp1", "exp2")
_MOVES = {Move(code).label: Move(code) for code in range(8)}


def table_of(summary: dict) -> dict[str, Move]:
    """The completed follow-side neurons of a run's ``summary.json``: situation -> movement."""
    follow = summary["follow"]
    return {e["situation"]: _MOVES[e["move"]] for e in summary["learned"]
            if e["cluster"] == follow and e["complete"] and "?" not in e["situation"]}


def setting_of(evaluation: dict) -> Setting:
    """The `Setting` an ``evaluate.json`` was run with, without the limiter."""
    setting = setting_for(evaluation["protocol"], paper=evaluation["paper_protocol"],
                          restored=evaluation["restored"])
    params = setting.params
    for assignment in evaluation["sets"]:
        params = override(params, assignment)
    return replace(setting, params=params, noise_scale=evaluation["noise_scale"],
                   front_offset_m=evaluation["front_offset_m"], limiter=False)


def _drive(evaluation: dict, seed: int, table: dict[str, Move], arenas) -> list[dict]:
    """The summaries of ``arenas`` run in order, the reference driving ``table``."""
    from sim.backends.oracle import PerceivedOracle
    from sim.loop import run_experiment
    setting = setting_of(evaluation)
    oracle = PerceivedOracle(seed=seed, params=setting.params, layer=4, table=table)
    return [run_experiment(arena, oracle, duration_s=evaluation["duration_s"], seed=seed,
                           sensors=setting.sensors(), forward_speed=evaluation["forward_speed_m_s"],
                           turn_rate=evaluation["turn_rate_rad_s"], limiter=False).summary()
            for arena in arenas]


def _run_seed(directory: Path, evaluation: dict, seed: int, cells: bool) -> tuple[list, list]:
    """The rows of ``seed``'s runs and, with ``cells``, of each cell replaced in those below
    `TARGET`."""
    from sim.wanted import wanted_for
    learned = [json.loads((directory / f"seed{seed}" / f"{a}-golden" / "summary.json")
                          .read_text()) for a in ARENAS]
    tables = [table_of(s) for s in learned]
    table = {k: v for t in tables for k, v in t.items()}   # the two sides' letters differ
    rows = [{"seed": seed, "arena": arena,
             "table_in_band_last_500s": s["in_band_fraction_last_500s"],
             "table_collisions": s["collisions"],
             "learned_in_band_last_500s": run["in_band_fraction_last_500s"],
             "learned_collisions": run["collisions"]}
            for arena, s, run in zip(ARENAS, _drive(evaluation, seed, table, ARENAS), learned)]
    swaps = []
    for k, row in enumerate(rows):
        if not cells or row["table_in_band_last_500s"] >= TARGET:
            continue
        follow = Side[learned[k]["follow"].upper()]
        for situation, move in sorted(tables[k].items()):
            wanted = wanted_for(situation, follow)
            if move == wanted:
                continue
            s = _drive(evaluation, seed, {**table, situation: wanted}, ARENAS[:k + 1])[-1]
            swaps.append({"seed": seed, "arena": row["arena"], "situation": situation,
                          "learned": move.label, "wanted": wanted.label,
                          "in_band_last_500s": s["in_band_fraction_last_500s"],
                          "collisions": s["collisions"],
                          "table_in_band_last_500s": row["table_in_band_last_500s"]})
    return rows, swaps


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.final_table", description=__doc__.splitlines()[0])
    p.add_argument("evaluation", type=Path, help="an evaluation directory of the golden model "
                   "(out/evaluate/<label>/, with evaluate.json and seed<N>/exp1-golden/...)")
    p.add_argument("--seeds", type=cli.seed_list, default=None,
                   help="comma-separated seeds (default: the evaluation's)")
    p.add_argument("--jobs", type=cli.positive_int, default=None,
                   help="seeds run at once (default: the CPU count)")
    p.add_argument("--cells", action="store_true",
                   help="also, for each run below the target, every learned cell that differs "
                        "from the wanted table replaced by its wanted movement, one at a time")
    args = p.parse_args(argv)
    try:
        evaluation = json.loads((args.evaluation / "evaluate.json").read_text())
    except (OSError, ValueError) as e:
        p.error(f"{args.evaluation}: no readable evaluate.json ({e.__class__.__name__})")
    if evaluation.get("backend") != "golden":
        p.error(f"{args.evaluation}: an evaluation of the golden model is needed, not of "
                f"{evaluation.get('backend')!r}")
    known = sorted({r["seed"] for r in evaluation["runs"]})
    seeds = known if args.seeds is None else args.seeds
    missing = [s for s in seeds if s not in known]
    if missing:
        p.error(f"--seeds: {missing} not in the evaluation (its seeds: {known})")
    for seed in seeds:
        for arena in ARENAS:
            f = args.evaluation / f"seed{seed}" / f"{arena}-golden" / "summary.json"
            if not f.is_file():
                p.error(f"{f}: missing (the evaluation's run files are needed)")
    jobs = min(args.jobs or os.cpu_count() or 1, len(seeds))
    with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
        done = [f.result() for f in [pool.submit(_run_seed, args.evaluation, evaluation, s,
                                                  args.cells) for s in seeds]]
    rows = [r for seed_rows, _ in done for r in seed_rows]
    swaps = [c for _, seed_swaps in done for c in seed_swaps]
    print(f"{args.evaluation}: final learned tables on the layer-4 winners, no learning, "
          f"{evaluation['duration_s']:g} s per run; in band over the last 500 s, collisions "
          "(the learned run's in brackets)")
    for r in rows:
        print(f"seed {r['seed']}  {r['arena']}  {r['table_in_band_last_500s']:6.1%}, "
              f"{r['table_collisions']:3d}   [{r['learned_in_band_last_500s']:6.1%}, "
              f"{r['learned_collisions']:3d}]")
    for arena in ARENAS:
        these = [r for r in rows if r["arena"] == arena]
        at = {k: sum(r[f"{k}_in_band_last_500s"] >= TARGET for r in these)
              for k in ("table", "learned")}
        hits = {k: sum(r[f"{k}_collisions"] for r in these) for k in ("table", "learned")}
        print(f"{arena}: runs at {TARGET:.0%} or more: table {at['table']}, learned "
              f"{at['learned']} of {len(these)}; collisions: table {hits['table']}, learned "
              f"{hits['learned']}")
    for c in swaps:
        print(f"seed {c['seed']}  {c['arena']}  {c['situation']} {c['learned']} -> {c['wanted']}: "
              f"{c['in_band_last_500s']:6.1%}, {c['collisions']:3d}   (the table: "
              f"{c['table_in_band_last_500s']:6.1%})")
    (args.evaluation / "final_table.json").write_text(
        json.dumps({"runs": rows, "cells": swaps}, indent=2) + "\n")
    print(args.evaluation / "final_table.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
