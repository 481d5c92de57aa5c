"""Where a run's collisions come from: the controller's state at each contact, from the run's files.

A run directory (``sim.output.files``) has the trajectory (pose, command, laser minima, closest
sonar, the follow side's layer-4 winner and whether a learning movement drives the motor, per
physics step), the TD log (``episodes.csv``, which names the situation of every layer-4 neuron that
learned) and the learned table (``summary.json``). This finds each contact onset again from the
poses (`sim.world.clearance.box_clearance` below ``CONTACT_M``; the world counts a collision when
the robot starts touching a wall while touching none) and reports, per onset: the layer-4 winner
and the situation it stands for, the command and how long it had been held, whether it was a
learning movement, what that neuron had learned, and the frame's own situation at the paper's
letters (front D/E at ``turn_near``, the follow side near/target/far at ``turn_near`` /
``turn_far``, the orientation I/J/K from the closest sonar).

    python -m sim.research.collisions out/evaluate/nolimiter/seed0/exp1-golden [...]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from model.blocks.receptors import orientation
from model.params import DEFAULT
from sim.world.arena import load_arena
from sim.world import pioneer
from sim.world.clearance import box_clearance

__all__ = ["contacts", "main"]

CONTACT_M = 0.002          # body within this of a wall: touching (pymunk's slop is below it)


_RADIUS = float(np.hypot(max(pioneer.BODY_FRONT_M, pioneer.BODY_REAR_M), pioneer.BODY_WIDTH_M / 2))


def _centre_distance(walls, xy: np.ndarray) -> np.ndarray:
    """Distance from each point of ``xy`` (N, 2) to the nearest wall segment."""
    best = np.full(len(xy), np.inf)
    for a, e in zip(walls.a, walls.e):
        u = np.clip(((xy - a) @ e) / (e @ e), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(xy - a - u[:, None] * e).T))
    return best


def _frame_situation(d_front: float, d_side: float, sonar: int, follow: int) -> str:
    lp = DEFAULT.learning
    near, mid, far = ("A", "B", "C") if follow == 0 else ("F", "G", "H")
    orient = "IJK"[orientation(sonar, follow)]
    front = "D" if d_front < lp.turn_near_m else "E"
    side = near if d_side < lp.turn_near_m else far if d_side > lp.turn_far_m else mid
    return orient + front + side


def contacts(run_dir: str | Path) -> list[dict]:
    """One dict per contact onset of the run in ``run_dir``."""
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    follow = 0 if summary["follow"] == "left" else 1
    arena = load_arena(run_dir / "arena.json")
    rows = list(csv.DictReader((run_dir / "trajectory.csv").open()))
    t = np.array([float(r["time_s"]) for r in rows])
    pose = [(float(r["x_m"]), float(r["y_m"]), np.radians(float(r["heading_deg"]))) for r in rows]
    # the exact clearance only where the body's circumscribed circle reaches a wall
    xy = np.array([p[:2] for p in pose])
    touching = np.zeros(len(rows), bool)
    for k in np.flatnonzero(_centre_distance(arena.walls, xy) < _RADIUS + CONTACT_M):
        touching[k] = box_clearance(arena.walls, pose[k]) < CONTACT_M
    onsets = np.flatnonzero(touching & ~np.concatenate(([False], touching[:-1])))
    learned = {e["index"]: e for e in summary["learned"] if e["cluster"] == summary["follow"]}
    side_key = "d_left_m" if follow == 0 else "d_right_m"
    out = []
    for k in onsets:
        r = rows[k]
        j = start = k
        while start > 0 and rows[start - 1]["move"] == r["move"]:
            start -= 1
        l4 = int(r["l4_active"]) if r["l4_active"] not in ("", "-1") else -1
        while j > 0 and rows[j - 1]["l4_active"] == r["l4_active"]:
            j -= 1
        out.append({
            "time_s": float(t[k]), "l4": l4, "l4_situation": learned[l4]["situation"] if l4 in learned else "?",
            "l4_held_s": float(t[k] - t[j]),
            "move": r["move"], "move_held_s": float(t[k] - t[start]),
            "learning": r["learning"] == "1",
            "learned": learned[l4]["move"] if l4 in learned and learned[l4]["complete"] else None,
            "frame_situation": _frame_situation(float(r["d_front_m"]), float(r[side_key]),
                                                int(r["closest_sonar"]), follow),
            "d_front_m": float(r["d_front_m"]), "d_side_m": float(r[side_key]),
            "closest_sonar": int(r["closest_sonar"]),
        })
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.research.collisions", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path, help="run directories (sim.output.files)")
    p.add_argument("--json", action="store_true", help="one JSON line per contact")
    args = p.parse_args(argv)
    for run in args.runs:
        summary = json.loads((run / "summary.json").read_text())
        found = contacts(run)
        print(f"{run}: {summary['collisions']} collisions counted, {len(found)} contact onsets")
        for c in found:
            if args.json:
                print(json.dumps({"run": str(run), **c}))
                continue
            print(f"  {c['time_s']:8.2f} s  L4 {c['l4']:2d} {c['l4_situation']:>3s} "
                  f"(held {c['l4_held_s']:5.1f} s)  {c['move']:<13s} held {c['move_held_s']:5.1f} s  "
                  f"{'learning' if c['learning'] else 'learned '} ({c['learned']})  frame {c['frame_situation']} "
                  f"front {c['d_front_m']:.2f} side {c['d_side_m']:.2f} sonar {c['closest_sonar']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())


def band_losses(run_dir: str | Path, last_s: float = 500.0) -> dict:
    """Over the last ``last_s`` of the run in ``run_dir``: the samples out of the band, counted
    by what drove the robot then: a learning movement; the layer-4 winner's learned movement;
    another movement (latched before the winner took over, or none learned); each further split
    by whether the winner names the frame's situation and whether its learned movement is the
    wanted one (`sim.wanted`)."""
    from model.frame import Move, Side
    from sim.metrics import BAND_M
    from sim.wanted import wanted_for
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    follow = 0 if summary["follow"] == "left" else 1
    side = Side.LEFT if follow == 0 else Side.RIGHT
    learned = {e["index"]: e for e in summary["learned"] if e["cluster"] == summary["follow"]}
    rows = list(csv.DictReader((run_dir / "trajectory.csv").open()))
    t_end = float(rows[-1]["time_s"])
    side_key = "d_left_m" if follow == 0 else "d_right_m"
    counts: dict[str, int] = {}
    total = out = 0
    for r in rows:
        if float(r["time_s"]) <= t_end - last_s:
            continue
        total += 1
        d = float(r[side_key])
        if BAND_M[0] <= d <= BAND_M[1]:
            continue
        out += 1
        l4 = int(r["l4_active"]) if r["l4_active"] not in ("", "-1") else -1
        e = learned.get(l4)
        if r["learning"] == "1":
            what = "learning"
        elif e is not None and e["complete"] and r["move"] == e["move"]:
            what = "winner's learned"
        else:
            what = "other"
        names = e is not None and e["situation"] == _frame_situation(
            float(r["d_front_m"]), d, int(r["closest_sonar"]), follow)
        wanted = e is not None and e["complete"] and \
            Move(int(wanted_for(e["situation"], side))).label == e["move"]
        key = f"{what}; winner {'names' if names else 'misnames'} the frame; " \
              f"{'wanted' if wanted else 'not wanted'}"
        counts[key] = counts.get(key, 0) + 1
    return {"samples": total, "out_of_band": out, "by_cause": counts}
