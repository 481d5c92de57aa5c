"""The turn round the middle wall's end of exp1 and exp2: ``python -m sim.research.wall_end``.

exp1 and exp2's room (`sim/world/arenas/exp1.json`) takes a wall-following robot through a
180-degree turn round the free end of its middle wall. There the followed wall ends: the
follow-side laser region (-90 to -30 degrees, or 30 to 90) loses it whenever the end falls
behind the robot's side, and reads 2 m, and the robot must keep turning to find it again. So a
pass costs time out of the sensed 0.8-1.2 m band however well the walls are followed, even while
the robot circles the end inside the band; whether the last 500 s hold a pass depends on where
the robot is on its lap, that is on how long it spent learning.

For each exp1 and exp2 run of the given evaluations (``<evaluation>/seed<n>/exp1-<backend>/``),
or for run directories themselves, this reads ``trajectory.csv`` and reports each pass (the
robot's centre within `RADIUS_M` of the end, on the end's side of it, for at least `MIN_PASS_S`):
when, how long, and the time out of band during it, as sensed and all round (the wall behind the
laser's field counted, `sim.world.laser.side_all_round`: how much of it the robot was inside the
band while its laser did not see the end). Per evaluation: the passes after the first
`SETTLED_S` (the first pass comes while the network is still learning), their median time out of
band, and how many runs reach the target, and would with no time out of band at the end in their
last 500 s.

    python -m sim.research.wall_end out/evaluate/nolimiter out/evaluate/oracle-l4_nolimiter
"""

from __future__ import annotations

import csv
import json
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim import cli
from sim.metrics import LAST_WINDOW_S, in_band
from sim.research.report import TARGET
from sim.world.arena import load_arena
from sim.world.laser import side_all_round

__all__ = ["ARENAS", "END_M", "Pass", "at_the_end", "passes", "Track", "read_track",
           "run_passes", "main"]

ARENAS = ("exp1", "exp2")   # the rooms with the middle wall
END_M = (6.0, 3.0)   # the middle wall's end: the midpoint of its 0.1-m end face (exp1.json)
RADIUS_M = 1.8       # CHOICE: the band's outer edge, 1.2 m, and room for the swing out round it
SOUTH_M = 0.5        # CHOICE: only points at most this far south of the end (y >= 2.5 m), so
                     # that driving along the middle wall's sides is not counted
MIN_PASS_S = 20.0    # CHOICE: a whole turn takes 85-195 s at the defaults' speeds (measured on
                     # the references and the learned runs); a shorter stay is a graze
SETTLED_S = 500.0    # passes that start later are the learned network's, not the first lap's


@dataclass(frozen=True)
class Pass:
    """One pass round the end: the times of its first and last samples, its time out of the
    band (s), as sensed and all round."""
    start_s: float
    end_s: float
    out_of_band_s: float
    out_of_band_all_round_s: float


def at_the_end(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether the robot's centre is within `RADIUS_M` of `END_M`, at most `SOUTH_M` south of
    it."""
    return (np.hypot(x - END_M[0], y - END_M[1]) < RADIUS_M) & (y >= END_M[1] - SOUTH_M)


def passes(time_s: np.ndarray, x: np.ndarray, y: np.ndarray, d_follow: np.ndarray,
           d_all_round: np.ndarray, *, period_s: float) -> list[Pass]:
    """The passes round `END_M` in a trajectory sampled every ``period_s``: each stay
    `at_the_end` of `MIN_PASS_S` or more, with its time out of the band (`sim.metrics.in_band`)
    on the follow side, sensed (``d_follow``) and all round (``d_all_round``)."""
    near = at_the_end(x, y)
    out, out_all_round = ~in_band(d_follow), ~in_band(d_all_round)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], near.astype(np.int8), [0]))))
    found = []
    for first, stop in zip(edges[::2], edges[1::2]):
        if time_s[stop - 1] - time_s[first] >= MIN_PASS_S:
            found.append(Pass(float(time_s[first]), float(time_s[stop - 1]),
                              float(np.count_nonzero(out[first:stop]) * period_s),
                              float(np.count_nonzero(out_all_round[first:stop]) * period_s)))
    return found


@dataclass(frozen=True)
class Track:
    """A run's trajectory as `run_passes` and `sim.research.timeline` read it: per sample the
    time (s), the centre (m), the follow-side distance as sensed and all round (m), whether a
    learning movement ran (None for a trajectory without that column); and its summary."""
    time_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    d_follow_m: np.ndarray
    d_all_round_m: np.ndarray
    learning: np.ndarray | None
    summary: dict

    @property
    def period_s(self) -> float:
        return self.summary["period_ms"] / 1000.0


def read_track(run: Path) -> Track:
    """The `Track` of the run in directory ``run`` (`sim.output.files`)."""
    summary = json.loads((run / "summary.json").read_text())
    key = "d_right_m" if summary["follow"] == "right" else "d_left_m"
    arena = load_arena(run / "arena.json")
    with (run / "trajectory.csv").open() as f:
        header, *rows = csv.reader(f)
    table = np.array(rows, dtype=str).reshape(len(rows), len(header))
    t, x, y, h, d = (table[:, header.index(k)].astype(float)
                     for k in ("time_s", "x_m", "y_m", "heading_deg", key))
    learning = table[:, header.index("learning")] == "1" if "learning" in header else None
    return Track(t, x, y, d, side_all_round(arena.walls, x, y, np.radians(h), arena.follow),
                 learning, summary)


def run_passes(run: Path) -> tuple[list[Pass], float, dict]:
    """The passes of the run in directory ``run`` (`sim.output.files`), the fraction of its last
    500 s out of band `at_the_end`, and its summary."""
    k = read_track(run)
    last = k.time_s >= k.summary["model_seconds"] - LAST_WINDOW_S
    lost_there = (float(np.mean((at_the_end(k.x_m, k.y_m) & ~in_band(k.d_follow_m))[last]))
                  if last.any() else 0.0)
    return (passes(k.time_s, k.x_m, k.y_m, k.d_follow_m, k.d_all_round_m, period_s=k.period_s),
            lost_there, k.summary)


def _runs(path: Path) -> list[Path]:
    if (path / "trajectory.csv").exists():
        return [path]
    runs = [r for r in path.glob("seed*/exp*-*")
            if r.name.split("-")[0] in ARENAS and (r / "trajectory.csv").exists()]
    return sorted(runs, key=lambda r: (r.name.split("-")[0], int(r.parent.name[4:])))


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m sim.research.wall_end", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", type=Path,
                   help="evaluation directories (seed<n>/exp1-<backend>/...) or run directories")
    args = p.parse_args(argv)
    for path in args.paths:
        runs = _runs(path)
        if not runs:
            p.error(f"{path}: no exp1 or exp2 run with a trajectory.csv")
        print(f"{path}: passes round the middle wall's end (start-end s: time out of band)")
        settled, settled_all_round, there, reach, reach_without = [], [], 0, 0, 0
        for run in runs:
            try:
                found, lost_there, s = run_passes(run)
            except (OSError, ValueError, KeyError) as e:
                p.error(f"{run}: not a readable run ({e.__class__.__name__}: {e})")
            band = s["in_band_fraction_last_500s"]
            there += lost_there > 0
            reach += band >= TARGET
            reach_without += band + lost_there >= TARGET
            settled += [q.out_of_band_s for q in found if q.start_s >= SETTLED_S]
            settled_all_round += [q.out_of_band_all_round_s for q in found
                                  if q.start_s >= SETTLED_S]
            print(f"  {run.parent.name}/{run.name}: in band {band:.1%} of the last 500 s, "
                  f"{lost_there:.1%} out of it at the end; "
                  + (" ".join(f"{q.start_s:.0f}-{q.end_s:.0f}: {q.out_of_band_s:.1f} s "
                              f"({q.out_of_band_all_round_s:.1f} s all round)"
                              for q in found) or "no pass"))
        if settled:
            noun = "pass" if len(settled) == 1 else "passes"
            print(f"  {len(settled)} {noun} after {SETTLED_S:g} s: a median of "
                  f"{statistics.median(settled):.1f} s out of band each "
                  f"({min(settled):.1f}-{max(settled):.1f} s), all round "
                  f"{statistics.median(settled_all_round):.1f} s "
                  f"({min(settled_all_round):.1f}-{max(settled_all_round):.1f} s)")
        print(f"  {there} of {len(runs)} runs are out of band at the end in their last 500 s; "
              f"{reach} reach {TARGET:.0%}, {reach_without} would with no time out of band there")
    return 0


if __name__ == "__main__":
    sys.exit(main())
