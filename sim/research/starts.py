"""How settled the layer-4 winner is when a learning movement starts: ``python -m sim.research.starts``.

A learning movement (a TD episode, Sec. III-F) starts or resumes on an output spike of its
layer-4 neuron while that neuron is its cluster's active one, and runs for an epoch whatever
the winner does next. Near a class boundary the winner can change every few hundred ms; a
movement started on such a winner is scored in the situation of the neuron that wins next, not
its own. `LearningParams.start_hold_ms` makes a movement wait until its neuron has held for
that long.

For each run of the given evaluations (``<evaluation>/seed<n>/<experiment>-<backend>/``), or for
run directories themselves, this reads ``trajectory.csv``'s ``l4_active`` and ``learning``
(`sim.output.files`) and finds every step at which a learning movement starts (``learning``
from 0 to 1; a movement that starts in the step another ends is not seen) and how long the
follow side's winner of that step stays the winner from there. Per experiment: the starts, the
median time the winner held, and the share of starts whose winner held less than `BRIEF_S`.

    python -m sim.research.starts out/evaluate/nolimiter
"""

from __future__ import annotations

import csv
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim import cli
from sim.research import timeline

__all__ = ["BRIEF_S", "Start", "starts", "read_run", "main"]

BRIEF_S = 0.5   # a winner that holds less than this after the start: two or three layer-4 ISIs


@dataclass(frozen=True)
class Start:
    time_s: float    # the step at which the learning movement started
    winner: int      # the follow side's active layer-4 neuron then (its index in the cluster)
    held_s: float    # how long it stayed the winner from that step (whole steps)


def starts(time_s: np.ndarray, l4_active: np.ndarray, learning: np.ndarray) -> list[Start]:
    """Every start of a learning movement in a run's steps (``learning`` from 0 to 1), with the
    winner of that step and how long it held: the steps from the start to the first with
    another winner (or the run's end), each one step period long."""
    t = np.asarray(time_s, float)
    active = np.asarray(l4_active, int)
    running = np.asarray(learning, int)
    if len(t) < 2:
        return []
    period = float(np.median(np.diff(t)))
    found = []
    for i in np.flatnonzero((running[1:] == 1) & (running[:-1] == 0)) + 1:
        other = np.flatnonzero(active[i:] != active[i])
        steps = int(other[0]) if len(other) else len(active) - i
        found.append(Start(float(t[i]), int(active[i]), steps * period))
    return found


def read_run(run: Path) -> list[Start]:
    """The `starts` of the run in directory ``run``; a ValueError if its trajectory has no
    ``l4_active`` and ``learning`` (a backend that does not report them)."""
    with (run / "trajectory.csv").open() as f:
        header, *rows = csv.reader(f)
    if "l4_active" not in header or "learning" not in header:
        raise ValueError("no l4_active and learning columns")
    table = np.array(rows, dtype=str).reshape(len(rows), len(header))
    if len(rows) and table[0, header.index("learning")] == "":
        raise ValueError("its backend does not report l4_active and learning")
    col = {k: table[:, header.index(k)] for k in ("time_s", "l4_active", "learning")}
    return starts(col["time_s"].astype(float), col["l4_active"].astype(int),
                  col["learning"].astype(int))


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.starts", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", type=Path,
                   help="evaluation directories (seed<n>/exp1-<backend>/...) or run directories")
    args = p.parse_args(argv)
    for path in args.paths:
        runs = [path] if (path / "trajectory.csv").exists() else timeline.runs(path)
        if not runs:
            p.error(f"{path}: no run with a trajectory.csv")
        by_experiment: dict[str, list[float]] = {}
        for run in runs:
            try:
                found = read_run(run)
            except (OSError, ValueError) as e:
                p.error(f"{run}: not a readable run ({e})")
            by_experiment.setdefault(run.name.split("-")[0], []).extend(s.held_s for s in found)
        print(f"{path}: learning movements started, and how long their winner held after")
        for name, held in by_experiment.items():
            if not held:
                print(f"  {name}: no learning movement started")
                continue
            brief = sum(h < BRIEF_S for h in held) / len(held)
            print(f"  {name}: {len(held)} starts; the winner held a median of "
                  f"{statistics.median(held):.2f} s after, less than {BRIEF_S:g} s "
                  f"at {brief:.0%} of them")
    return 0


if __name__ == "__main__":
    sys.exit(main())
