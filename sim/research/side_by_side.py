"""Several evaluations in one figure: ``python -m sim.research.side_by_side out/evaluate/A
out/evaluate/B ... --out side_by_side.png``.

Each folder is one `sim.research.evaluate` (or `make evaluate`) output, read from its
``report.json``; the figure is `sim.research.report.strip_plot` with one column per experiment
and evaluation, labelled by the folder's name, and each report's table is printed below its
name. It puts, for example, the learned defaults beside the rule-based references
(``BACKEND=oracle-l4``) that bound them (docs/learning.md, "What the perception allows")."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sim import cli
from sim.research.report import strip_plot, table

__all__ = ["read_reports", "main"]


def read_reports(folders: list[Path]) -> dict[str, dict]:
    """The ``report.json`` of each folder, by the folder's name; ValueError naming a folder
    that has none, or one named twice."""
    reports = {}
    for folder in folders:
        path = Path(folder) / "report.json"
        try:
            rep = json.loads(path.read_text())
        except OSError:
            raise ValueError(f"{str(folder)!r} has no report.json (a make evaluate output folder?)"
                             ) from None
        except ValueError:
            raise ValueError(f"{str(path)!r} is not JSON") from None
        if not isinstance(rep, dict) or "runs" not in rep or "experiments" not in rep:
            raise ValueError(f"{str(path)!r} is not an evaluation report")
        name = Path(folder).name
        if name in reports:
            raise ValueError(f"two folders are named {name!r}")
        reports[name] = rep
    return reports


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.side_by_side",
                   description=__doc__.split("\n\n")[0])
    p.add_argument("folders", nargs="+", type=Path, help="make evaluate output folders")
    p.add_argument("--out", type=Path, default=Path("out/evaluate/side_by_side.png"),
                   help="the PNG (default out/evaluate/side_by_side.png)")
    p.add_argument("--title", default="in band over the last 500 s, by evaluation")
    args = p.parse_args(argv)
    try:
        reports = read_reports(args.folders)
    except ValueError as e:
        p.error(str(e))
    try:
        cli.writable_dir(str(args.out.parent))
    except argparse.ArgumentTypeError as e:
        p.error(f"--out: {e}")
    strip_plot(reports, args.out, title=args.title)
    for name, rep in reports.items():
        print(f"{name}\n{table(rep)}\n")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
