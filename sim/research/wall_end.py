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
last 500 s. Where the trajectory has the wheels' movement (``driven``), each pass is also split
into its losses, the stretches with the wall lost (the region at the 2-m clamp), and each loss
into the time before the wheels first turn toward the follow side (the perception's lag: the
robot drives on as it was) and the time after it until the wall is seen again.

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

from model.frame import D_MAX_M, Move
from sim import cli
from sim.metrics import LAST_WINDOW_S, in_band
from sim.research.report import TARGET
from sim.world.arena import load_arena
from sim.world.laser import side_all_round

__all__ = ["ARENAS", "END_M", "Loss", "Pass", "at_the_end", "losses", "passes", "Track",
           "read_track", "run_passes", "main"]

ARENAS = ("exp1", "exp2")   # the rooms with the middle wall
END_M = (6.0, 3.0)   # the middle wall's end: the midpoint of its 0.1-m end face (exp1.json)
RADIUS_M = 1.8       # CHOICE: the band's outer edge, 1.2 m, and room for the swing out round it
SOUTH_M = 0.5        # CHOICE: only points at most this far south of the end (y >= 2.5 m), so
                     # that driving along the middle wall's sides is not counted
MIN_PASS_S = 20.0    # CHOICE: a whole turn takes 85-195 s at the defaults' speeds (measured on
                     # the references and the learned runs); a shorter stay is a graze
SETTLED_S = 500.0    # passes that start later are the learned network's, not the first lap's


@dataclass(frozen=True)
class Loss:
    """A stretch with the follow-side wall lost: the times of its first sample and of the first
    sample that sees the wall again (s), and the time from its start until the wheels first turn
    toward the follow side (s; None: they did not before the wall came back)."""
    start_s: float
    end_s: float
    to_turn_s: float | None


@dataclass(frozen=True)
class Pass:
    """One pass round the end: the times of its first and last samples, its time out of the
    band (s), as sensed and all round, and its `losses` (empty without the wheels' movement)."""
    start_s: float
    end_s: float
    out_of_band_s: float
    out_of_band_all_round_s: float
    losses: tuple[Loss, ...] = ()


def losses(time_s: np.ndarray, d_follow: np.ndarray, toward: np.ndarray) -> list[Loss]:
    """The stretches of ``d_follow`` at the 2-m clamp (`model.frame.D_MAX_M`: no wall within the
    region), each with the time until the first sample of ``toward`` (per sample: the wheels
    turn toward the follow side) within it; a stretch the samples end in is left out."""
    lost = d_follow >= D_MAX_M
    edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.astype(np.int8), [0]))))
    found = []
    for first, stop in zip(edges[::2], edges[1::2]):
        if stop == lost.size:
            break
        turned = np.flatnonzero(toward[first:stop])
        found.append(Loss(float(time_s[first]), float(time_s[stop]),
                          float(time_s[first + turned[0]] - time_s[first]) if turned.size
                          else None))
    return found


def at_the_end(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether the robot's centre is within `RADIUS_M` of `END_M`, at most `SOUTH_M` south of
    it."""
    return (np.hypot(x - END_M[0], y - END_M[1]) < RADIUS_M) & (y >= END_M[1] - SOUTH_M)


def passes(time_s: np.ndarray, x: np.ndarray, y: np.ndarray, d_follow: np.ndarray,
           d_all_round: np.ndarray, *, period_s: float,
           toward: np.ndarray | None = None) -> list[Pass]:
    """The passes round `END_M` in a trajectory sampled every ``period_s``: each stay
    `at_the_end` of `MIN_PASS_S` or more, with its time out of the band (`sim.metrics.in_band`)
    on the follow side, sensed (``d_follow``) and all round (``d_all_round``), and, given
    ``toward`` (per sample: the wheels turn toward the follow side), its `losses`."""
    near = at_the_end(x, y)
    out, out_all_round = ~in_band(d_follow), ~in_band(d_all_round)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], near.astype(np.int8), [0]))))
    found = []
    for first, stop in zip(edges[::2], edges[1::2]):
        if time_s[stop - 1] - time_s[first] >= MIN_PASS_S:
            lost = () if toward is None else tuple(
                losses(time_s[first:stop], d_follow[first:stop], toward[first:stop]))
            found.append(Pass(float(time_s[first]), float(time_s[stop - 1]),
                              float(np.count_nonzero(out[first:stop]) * period_s),
                              float(np.count_nonzero(out_all_round[first:stop]) * period_s),
                              lost))
    return found


@dataclass(frozen=True)
class Track:
    """A run's trajectory as `run_passes` and `sim.research.timeline` read it: per sample the
    time (s), the centre (m), the follow-side distance as sensed and all round (m), whether a
    learning movement ran and whether the wheels turned toward the follow side (each None for a
    trajectory without its column, ``learning`` or ``driven``); and its summary."""
    time_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    d_follow_m: np.ndarray
    d_all_round_m: np.ndarray
    learning: np.ndarray | None
    toward: np.ndarray | None
    summary: dict

    @property
    def period_s(self) -> float:
        return self.summary["period_ms"] / 1000.0


def read_track(run: Path) -> Track:
    """The `Track` of the run in directory ``run`` (`sim.output.files`)."""
    summary = json.loads((run / "summary.json").read_text())
    right = summary["follow"] == "right"
    key = "d_right_m" if right else "d_left_m"
    arena = load_arena(run / "arena.json")
    with (run / "trajectory.csv").open() as f:
        header, *rows = csv.reader(f)
    table = np.array(rows, dtype=str).reshape(len(rows), len(header))
    t, x, y, h, d = (table[:, header.index(k)].astype(float)
                     for k in ("time_s", "x_m", "y_m", "heading_deg", key))
    learning = table[:, header.index("learning")] == "1" if "learning" in header else None
    turn = (Move.RIGHT if right else Move.LEFT).label
    toward = (np.char.find(table[:, header.index("driven")], turn) >= 0
              if "driven" in header else None)
    return Track(t, x, y, d, side_all_round(arena.walls, x, y, np.radians(h), arena.follow),
                 learning, toward, summary)


def run_passes(run: Path) -> tuple[list[Pass], float, dict]:
    """The passes of the run in directory ``run`` (`sim.output.files`), the fraction of its last
    500 s out of band `at_the_end`, and its summary."""
    k = read_track(run)
    last = k.time_s >= k.summary["model_seconds"] - LAST_WINDOW_S
    lost_there = (float(np.mean((at_the_end(k.x_m, k.y_m) & ~in_band(k.d_follow_m))[last]))
                  if last.any() else 0.0)
    return (passes(k.time_s, k.x_m, k.y_m, k.d_follow_m, k.d_all_round_m, period_s=k.period_s,
                   toward=k.toward), lost_there, k.summary)


def _runs(path: Path) -> list[Path]:
    if (path / "trajectory.csv").exists():
        return [path]
    runs = [r for r in path.glob("seed*/exp*-*")
            if r.name.split("-")[0] in ARENAS and (r / "trajectory.csv").exists()]
    return sorted(runs, key=lambda r: (r.name.split("-")[0], int(r.parent.name[4:])))


def _print_losses(per_pass: list[list[Loss]]) -> None:
    """The losses of the wall in the given passes: how many a pass, how long, and the median
    time before and after the wheels turn toward the follow side."""
    every = [q for p in per_pass for q in p]
    if not every:
        return
    count = [len(p) for p in per_pass]
    turned = [q for q in every if q.to_turn_s is not None]
    line = (f"  the wall lost {statistics.median(count):g} times a pass (median, {min(count)}-"
            f"{max(count)}), {statistics.median(q.end_s - q.start_s for q in every):.1f} s "
            f"each (median)")
    if turned:
        before = statistics.median(q.to_turn_s for q in turned)
        after = statistics.median(q.end_s - q.start_s - q.to_turn_s for q in turned)
        line += (f"; the wheels turn toward the wall {before:.1f} s after it is lost and it is "
                 f"seen again {after:.1f} s later (medians of the {len(turned)} of {len(every)} "
                 "losses that turn)")
    print(line)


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
        settled_losses: list[list[Loss]] = []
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
            settled_losses += [list(q.losses) for q in found if q.start_s >= SETTLED_S]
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
            _print_losses(settled_losses)
        print(f"  {there} of {len(runs)} runs are out of band at the end in their last 500 s; "
              f"{reach} reach {TARGET:.0%}, {reach_without} would with no time out of band there")
    return 0


if __name__ == "__main__":
    sys.exit(main())
