"""`make noise`: the defaults at several multiples of the simulator's sensor noise.

The paper (Sec. V) says the controller copes with noisy sensors. This runs `make experiments`'
sequence with the defaults, without the safety limiter, at the validation seeds 5-9 and at 0x,
1x, 3x and 10x the noise of `sim.world.laser` (range +-5 mm, bearing +-0.7 mrad, uniform) and
`sim.world.sonar` (+-1 cm), and plots in band over the last 500 s against the scale. Each level's
runs go to ``<out>/<label>/`` as `make evaluate` writes them (seeds finished under the same
setting are read again, so 1x shares ``make evaluate LIMITER=0``'s runs); the table, figures and
plot to ``--table-dir``.

    python -m sim.research.noise_sweep                         # 0, 1, 3, 10; seeds 5-9; 1500 s
    python -m sim.research.noise_sweep --scales 0,1 --seeds 5 --duration 100
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from tqdm import tqdm

from sim import cli
from sim.research.departures import Setting
from sim.research.evaluate import evaluate_setting, label, sweep_options
from sim.research.report import TARGET, report, run_rows, save_figure

__all__ = ["SCALES", "markdown", "plot", "main"]

SCALES = (0.0, 1.0, 3.0, 10.0)


def markdown(reports: dict[float, dict], *, seeds: list[int], duration_s: float) -> str:
    """A row per noise scale: median / worst in band and collisions per experiment."""
    lines = [f"Golden backend, the defaults without the limiter, {duration_s:g} s per run, "
             f"seeds {','.join(map(str, seeds))}; each cell: median / worst in band over the "
             "last 500 s, runs at or above 95 %, collisions summed over the seeds.", "",
             "| sensor noise | exp1 | exp2 | exp3 |", "|---|---|---|---|"]
    for scale, rep in reports.items():
        cells = []
        for arena in ("exp1", "exp2", "exp3"):
            f = rep["experiments"][arena]["all"]
            cells.append(f"{f['median_in_band']:.1%} / {f['worst_in_band']:.1%}, "
                         f"{f['at_or_above_target']} of {f['runs']} >= 95 %, "
                         f"{f['collisions']} coll.")
        lines.append(f"| {scale:g}x | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(reports: dict[float, dict], path: Path, *, title: str) -> Path:
    """In band over the last 500 s against the noise scale: each run a point, the median a
    line, one colour per experiment; the x axis is symmetric-log so 0x shows."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    scales = sorted(reports)
    for k, (arena, colour) in enumerate((("exp1", "tab:blue"), ("exp2", "tab:orange"),
                                         ("exp3", "tab:green"))):
        med = []
        for s in scales:
            rows = [r for r in reports[s]["runs"] if r["arena"] == arena]
            x = s * (1 + 0.04 * (k - 1)) if s else 0.02 * (k - 1)
            ax.scatter([x] * len(rows), [100 * r["in_band_last_500s"] for r in rows], s=14,
                       color=colour, alpha=0.6, marker="o")
            med.append(100 * reports[s]["experiments"][arena]["all"]["median_in_band"])
        ax.plot(scales, med, color=colour, lw=1.5, label=f"{arena} median")
    ax.axhline(100 * TARGET, color="grey", ls="--", lw=1, label="target 95 %")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xticks(scales)
    ax.set_xticklabels([f"{s:g}x" for s in scales])
    ax.set_xlabel("sensor noise (multiple of the simulator's)")
    ax.set_ylabel("in 0.8-1.2 m band, last 500 s (%)")
    ax.set_ylim(0, 101)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    return save_figure(fig, path)


def _scales(text: str) -> list[float]:
    try:
        values = [float(s) for s in text.split(",")]
    except ValueError:
        values = []
    if not values or any(not math.isfinite(v) or v < 0 for v in values) \
            or len(set(values)) != len(values):
        raise ValueError(f"expected distinct comma-separated non-negative numbers, not {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.noise_sweep", description=__doc__.splitlines()[0])
    p.add_argument("--scales", default=",".join(f"{s:g}" for s in SCALES),
                   help="comma-separated multiples of the sensor noise (default 0,1,3,10)")
    sweep_options(p, table_dir="out/noise")
    args = p.parse_args(argv)
    scales = p.parsed("--scales", _scales, args.scales)
    seeds = args.seeds
    reports: dict[float, dict] = {}
    for scale in tqdm(scales, desc="noise levels", unit="level", disable=args.no_progress):
        setting = Setting(limiter=False, noise_scale=scale)
        results = evaluate_setting(setting, seeds=seeds, duration_s=args.duration,
                                   jobs=args.jobs, out=args.out / label(setting), reuse=True,
                                   progress=False)
        reports[scale] = report(run_rows(results))
        table = markdown(reports, seeds=seeds, duration_s=args.duration)
        (args.table_dir / "noise.md").write_text(table)
        (args.table_dir / "noise.json").write_text(json.dumps(
            {"seeds": seeds, "duration_s": args.duration,
             "reports": {f"{s:g}": r for s, r in reports.items()}}, indent=2) + "\n")
        plot(reports, args.table_dir / "noise.png",
             title=f"the defaults, no limiter, seeds {','.join(map(str, seeds))}")
    print(table, end="")
    print(f"{args.table_dir / 'noise.md'}, {args.table_dir / 'noise.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
