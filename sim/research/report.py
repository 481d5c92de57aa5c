"""The evaluation report: per run and per experiment, split into tuning and validation seeds.

Seeds 0-4 are the tuning seeds (a setting is tuned on them), 5-9 the validation seeds (a
setting is adopted on them); any other seed is "held-out". Per run: time in band over the last
500 s, collisions, steps the limiter vetoed, cul-de-sacs left. Per experiment, over all runs
and over each split: median and worst in band, runs at or above the 95 % target, collisions and
the runs with any, cul-de-sacs left of those entered or not. The band is the sensed one (the
quantity the paper plots); beside it, how many runs reach the target with the follow side's wall
behind the laser's field counted ("all round", `sim.world.laser.side_all_round`), which tells
time the robot was out of the band from time its laser did not see the wall it was following;
and how many reach it without a stall (`sim.metrics.is_stall`: `STALL_S` or more within
`STALL_RADIUS_M` of one point in the last 500 s), which tells a robot following the wall from one turning in place in a
corner inside the band.
"""

from __future__ import annotations

import statistics
from pathlib import Path

from sim.metrics import STALL_S, is_stall

__all__ = ["TUNING_SEEDS", "VALIDATION_SEEDS", "TARGET", "split_of", "run_rows", "save_figure",
           "experiment_figures", "report", "table", "strip_plot"]

TUNING_SEEDS = (0, 1, 2, 3, 4)
VALIDATION_SEEDS = (5, 6, 7, 8, 9)
TARGET = 0.95          # the fraction of the last 500 s in band that a run must reach (the target)
SPLITS = ("all", "tuning", "validation", "held-out")


def split_of(seed: int) -> str:
    """"tuning", "validation" or "held-out" for ``seed``."""
    return ("tuning" if seed in TUNING_SEEDS else "validation" if seed in VALIDATION_SEEDS
            else "held-out")


def run_rows(results: dict[int, dict[str, dict]]) -> list[dict]:
    """One row per run from each seed's summaries by experiment
    (`sim.research.evaluate.evaluate`)."""
    return [{"seed": seed, "arena": name, "split": split_of(seed),
             "in_band_last_500s": s["in_band_fraction_last_500s"],
             "in_band_all_round_last_500s": s["in_band_fraction_last_500s_all_round"],
             "collisions": s["collisions"],
             "longest_stay_last_500s_s": s.get("longest_stay_last_500s_s"),
             "vetoed_steps": s["limiter"]["vetoed_steps"],
             "vetoed_steps_last_500s": s["limiter"]["vetoed_steps_last_500s"],
             "escaped": sorted(k for k, v in s["regions"].items() if v["escaped"]),
             "regions": sorted(s["regions"])}
            for seed, by_name in results.items() for name, s in by_name.items()]


def experiment_figures(rows: list[dict]) -> dict | None:
    """Median, worst, runs at or above `TARGET`, collisions, cul-de-sacs left, over ``rows``
    (None for no rows)."""
    if not rows:
        return None
    band = [r["in_band_last_500s"] for r in rows]
    return {"runs": len(rows),
            "seeds": sorted(r["seed"] for r in rows),
            "median_in_band": statistics.median(band),
            "worst_in_band": min(band),
            "worst_seed": min(rows, key=lambda r: (r["in_band_last_500s"], r["seed"]))["seed"],
            "at_or_above_target": sum(b >= TARGET for b in band),
            "median_in_band_all_round": statistics.median(
                r["in_band_all_round_last_500s"] for r in rows),
            "at_or_above_target_all_round": sum(
                r["in_band_all_round_last_500s"] >= TARGET for r in rows),
            "at_or_above_target_no_stall": (
                None if any(r["longest_stay_last_500s_s"] is None for r in rows)
                else sum(r["in_band_last_500s"] >= TARGET
                         and not is_stall(r["longest_stay_last_500s_s"]) for r in rows)),
            "collisions": sum(r["collisions"] for r in rows),
            "runs_with_collisions": sum(r["collisions"] > 0 for r in rows),
            "vetoed_steps": sum(r["vetoed_steps"] for r in rows),
            "escaped": sum(len(r["escaped"]) for r in rows),
            "regions": sum(len(r["regions"]) for r in rows),
            "runs_all_escaped": sum(len(r["escaped"]) == len(r["regions"]) for r in rows
                                    if r["regions"])}


def report(rows: list[dict]) -> dict:
    """``{"target": ..., "runs": rows, "experiments": {arena: {split: figures}}}``; a split
    with no run is left out."""
    experiments = {}
    for arena in dict.fromkeys(r["arena"] for r in rows):
        mine = [r for r in rows if r["arena"] == arena]
        by_split = {"all": experiment_figures(mine)}
        for split in SPLITS[1:]:
            f = experiment_figures([r for r in mine if r["split"] == split])
            if f is not None:
                by_split[split] = f
        experiments[arena] = by_split
    return {"target": TARGET, "tuning_seeds": list(TUNING_SEEDS),
            "validation_seeds": list(VALIDATION_SEEDS), "runs": rows,
            "experiments": experiments}


def table(rep: dict) -> str:
    """The per-experiment figures as a markdown table, one row per experiment and split."""
    lines = ["| experiment | seeds | median in band | worst (seed) | runs >= 95 % | collisions "
             "(runs with any) | cul-de-sacs left | runs >= 95 % all round | runs >= 95 % "
             "without a stall |",
             "|---|---|---|---|---|---|---|---|---|"]
    for arena, by_split in rep["experiments"].items():
        for split, f in by_split.items():
            left = f"{f['escaped']} of {f['regions']}" if f["regions"] else "-"
            # "-" for a report written before the all-round count
            all_round = (f"{f['at_or_above_target_all_round']} of {f['runs']}"
                         if "at_or_above_target_all_round" in f else "-")
            moving = f.get("at_or_above_target_no_stall")
            moving = "-" if moving is None else f"{moving} of {f['runs']}"
            lines.append(f"| {arena} | {split} ({_seeds(f['seeds'])}) | "
                         f"{f['median_in_band']:.1%} | {f['worst_in_band']:.1%} "
                         f"({f['worst_seed']}) | {f['at_or_above_target']} of {f['runs']} | "
                         f"{f['collisions']} ({f['runs_with_collisions']}) | {left} | "
                         f"{all_round} | {moving} |")
    return "\n".join(lines)


def _seeds(seeds: list[int]) -> str:
    s = sorted(set(seeds))
    if s == list(range(s[0], s[-1] + 1)) and len(s) > 2:
        return f"{s[0]}-{s[-1]}"
    return ",".join(map(str, s))


_COLOURS = {"tuning": "tab:blue", "validation": "tab:orange", "held-out": "tab:green"}


def strip_plot(reports: dict[str, dict], path: Path, *, title: str) -> Path:
    """A strip plot of in band over the last 500 s, one column per experiment and setting
    (``reports``: report by setting label), each run a point coloured by its split, the
    median a bar; the 95 % target dashed. Written as PNG to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [(label, arena) for label, rep in reports.items() for arena in rep["experiments"]]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(columns) + 1.5), 4.2))
    seen = set()
    for i, (label, arena) in enumerate(columns):
        rows = [r for r in reports[label]["runs"] if r["arena"] == arena]
        for j, r in enumerate(sorted(rows, key=lambda r: r["seed"])):
            x = i + (j - (len(rows) - 1) / 2) * min(0.5 / max(len(rows), 1), 0.06)
            split = r["split"]
            if r["collisions"]:
                style = {"marker": "x", "color": _COLOURS[split]}
            else:
                style = {"marker": "o", "edgecolors": _COLOURS[split],
                         "facecolors": ("none" if is_stall(r["longest_stay_last_500s_s"])
                                        else _COLOURS[split])}
            ax.scatter(x, 100 * r["in_band_last_500s"], s=22, zorder=3, **style)
            seen.add(split)
        med = reports[label]["experiments"][arena]["all"]["median_in_band"]
        ax.plot([i - 0.3, i + 0.3], [100 * med] * 2, color="black", lw=1.5, zorder=2)
    ax.axhline(100 * TARGET, color="grey", ls="--", lw=1, label="target 95 %")
    ax.set_xticks(range(len(columns)))
    ax.set_xticklabels([a if len(reports) == 1 else f"{a}\n{label}" for label, a in columns],
                       fontsize=7, rotation=0 if len(reports) == 1 else 60,
                       ha="center" if len(reports) == 1 else "right")
    ax.set_ylabel("in 0.8-1.2 m band, last 500 s (%)")
    ax.set_ylim(0, 101)
    ax.set_title(title, fontsize=9)
    for split in (s for s in _COLOURS if s in seen):
        ax.scatter([], [], marker="o", color=_COLOURS[split], label=f"{split} seed")
    ax.scatter([], [], marker="x", color="black", label="run with a collision")
    ax.scatter([], [], marker="o", facecolors="none", edgecolors="black",
               label=f"run with a stall ({STALL_S:.0f} s in one place)")
    ax.plot([], [], color="black", lw=1.5, label="median")
    ax.legend(fontsize=7, loc="lower left")
    return save_figure(fig, path)


def save_figure(fig, path) -> Path:
    """``fig`` laid out and written to ``path`` (PNG, its folder made), then closed."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
