"""Where each run of an evaluation leaves the band, and why: ``python -m sim.research.timeline``.

One row per run (`make evaluate`'s ``seed<n>/<experiment>-<backend>/``), time along it: the
stretches out of the 0.8-1.2 m band as sensed (the figure the target counts) and all round (the
wall behind the laser's field counted, `sim.world.laser.side_all_round`), the passes round exp1
and exp2's middle wall's end (`sim.research.wall_end`), the stays of `sim.metrics.STALL_S` or
more within `sim.metrics.STALL_RADIUS_M` of one point (stalls), the learning movements, and
where a completed layer-4 neuron is learned again (relearning, `LearningParams.relearn_after_ms`;
read from ``episodes.csv``), with its situation. The last 500 s, which the target judges, are
shaded. It shows in one picture what decides a run's figure: a pass round the end inside the
last 500 s, a stall, or the controller's own misses.

    python -m sim.research.timeline out/evaluate/nolimiter     # writes .../timeline.png
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from sim import cli
from sim.metrics import LAST_WINDOW_S, STALL_RADIUS_M, STALL_S, in_band, stays
from sim.research.report import TARGET, save_figure
from sim.research.wall_end import ARENAS, passes, read_track

__all__ = ["intervals", "relearnings", "runs", "timeline_plot", "main"]


def intervals(mask: np.ndarray, time_s: np.ndarray, period_s: float) -> list[tuple[float, float]]:
    """The runs of True in ``mask`` as (start, width) in s, each sample ``period_s`` long."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], np.asarray(mask, np.int8), [0]))))
    return [(float(time_s[a]), (b - a) * period_s) for a, b in zip(edges[::2], edges[1::2])]


def relearnings(episodes: Path) -> list[tuple[float, str]]:
    """(time s, situation) of each time a neuron is learned again, from a run's ``episodes.csv``:
    the first epoch of a movement its current learning has already logged (a resumed movement
    logs its next epoch, not its first), timed at that epoch's update. Empty without the file."""
    if not episodes.exists():
        return []
    found, logged = [], {}
    with episodes.open() as f:
        for row in csv.DictReader(f):
            neuron = (row["cluster"], row["index"])
            seen = logged.setdefault(neuron, set())
            if row["epoch"] == "1" and row["movement"] in seen:
                found.append((float(row["time_s"]), row["situation"]))
                seen.clear()
            seen.add(row["movement"])
    return found


def runs(evaluation: Path) -> list[Path]:
    """The run directories of an evaluation with a trajectory, by experiment and then seed."""
    found = [r for r in evaluation.glob("seed*/exp*-*") if (r / "trajectory.csv").exists()]
    return sorted(found, key=lambda r: (r.name.split("-")[0], int(r.parent.name[4:])))


def timeline_plot(run_dirs: list[Path], path: Path, *, title: str) -> Path:
    """The timeline of ``run_dirs`` (one row each) as PNG at ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(11.0, 0.34 * len(run_dirs) + 1.6))
    end_s = 0.0
    for row, run in enumerate(run_dirs):
        k = read_track(run)
        s, p, t = k.summary, k.period_s, k.time_s
        y = len(run_dirs) - 1 - row
        end_s = max(end_s, s["model_seconds"])
        ax.broken_barh(intervals(~in_band(k.d_follow_m), t, p), (y - 0.4, 0.8),
                       color="#f4a6a6", lw=0)
        ax.broken_barh(intervals(~in_band(k.d_all_round_m), t, p), (y - 0.2, 0.4),
                       color="#b11", lw=0)
        if k.learning is not None:
            ax.broken_barh(intervals(k.learning, t, p), (y - 0.45, 0.1), color="tab:green",
                           lw=0)
        if run.name.split("-")[0] in ARENAS:
            ax.broken_barh([(q.start_s, q.end_s - q.start_s)
                            for q in passes(t, k.x_m, k.y_m, k.d_follow_m, k.d_all_round_m,
                                            period_s=p)],
                           (y - 0.45, 0.9), facecolors="none", edgecolors="tab:blue", lw=1.2)
        ax.broken_barh([(a, b - a) for a, b in stays(t, k.x_m, k.y_m) if b - a >= STALL_S],
                       (y - 0.45, 0.9), facecolors="none", edgecolors="tab:orange",
                       hatch="////", lw=0.8)
        for at, situation in relearnings(run / "episodes.csv"):
            ax.plot(at, y + 0.3, marker="v", color="black", ms=3.5, lw=0)
            ax.text(at, y + 0.42, situation, fontsize=4.5, ha="center", va="bottom")
        band = s["in_band_fraction_last_500s"]
        ax.text(1.005, y, f"{band:.1%}", transform=ax.get_yaxis_transform(), va="center",
                fontsize=7, fontweight="bold" if band >= TARGET else "normal")
    ax.axvspan(end_s - LAST_WINDOW_S, end_s, color="grey", alpha=0.12, lw=0)
    ax.set_yticks(range(len(run_dirs)))
    ax.set_yticklabels([f"{r.name.split('-')[0]} seed {r.parent.name[4:]}"
                        for r in reversed(run_dirs)], fontsize=7)
    ax.set_ylim(-0.6, len(run_dirs) - 0.4)
    ax.set_xlim(0, end_s)
    ax.set_xlabel("model time (s); right: in band over the last 500 s (bold: at the "
                  f"{TARGET:.0%} target)")
    ax.set_title(title, fontsize=9)
    ax.legend(handles=[
        Patch(color="#f4a6a6", label="out of the band as sensed"),
        Patch(color="#b11", label="out of it all round"),
        Patch(facecolor="none", edgecolor="tab:blue", label="a pass round the middle wall's end"),
        Patch(facecolor="none", edgecolor="tab:orange", hatch="////",
              label=f"a stall ({STALL_S:.0f} s within {STALL_RADIUS_M:g} m)"),
        Patch(color="tab:green", label="a learning movement"),
        Line2D([], [], marker="v", color="black", ms=3.5, lw=0,
               label="a neuron learned again (its situation)"),
        Patch(color="grey", alpha=0.25, label="the last 500 s")],
        fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.0 + 0.5 / len(run_dirs)),
        frameon=False)
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.timeline", description=__doc__.split("\n\n")[0])
    p.add_argument("evaluations", nargs="+", type=Path,
                   help="evaluation folders (seed<n>/<experiment>-<backend>/); each gets a "
                        "timeline.png")
    args = p.parse_args(argv)
    for evaluation in args.evaluations:
        found = runs(evaluation)
        if not found:
            p.error(f"{evaluation}: no run with a trajectory.csv")
        try:
            print(timeline_plot(found, evaluation / "timeline.png", title=str(evaluation)))
        except (OSError, ValueError, KeyError) as e:
            p.error(f"{evaluation}: not a readable evaluation ({e.__class__.__name__}: {e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
