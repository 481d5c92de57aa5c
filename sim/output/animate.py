"""The animation of a run, ``<run>/animation.gif``, made from the run's files after the run:
``python -m sim.output.animate out/sim/exp1-golden`` (``make animate RUN=...``) remakes it and the
page.

Two parts at ``SPEED`` times model time: the first ``WINDOW_S`` seconds (the network grows and
learns) and the last ``WINDOW_S`` seconds (what it learned). Each frame draws the arena's walls,
the path so far in the part, the body (``sim.world.pioneer``) and its heading, the three laser
regions of Fig. 18 as wedges to each region's minimum (the front one to where the laser saw the
wall: the minimum plus ``front_offset_m``), the closest sonar's cone, the 0.8-1.2 m band on the
follow side, and as text the movement commanded (and what the wheels drove if the safety limiter
vetoed part of it), whether it is a learning movement, and the follow side's active layer-4
neuron with its situation (``trajectory.csv``'s ``l4_active`` and ``learning``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Wedge
from tqdm import tqdm

from model.frame import D_MAX_M, Side
from sim.output import page
from sim.world.arena import Arena, load_arena
from sim.world.laser import REGION_BOUNDARIES_DEG
from sim.metrics import BAND_M
from sim.world.pioneer import (BODY_FRONT_M, BODY_REAR_M, BODY_WIDTH_M, LASER_FIRST_DEG,
                               LASER_LAST_DEG, LASER_X_M, SONAR_CONE_DEG, SONAR_POSES)

__all__ = ["animate_run", "frame_steps", "read_trajectory", "BODY_COLOR", "WALL_COLOR",
           "SPEED", "WINDOW_S", "FPS"]

SPEED = 20          # model seconds per second of animation
WINDOW_S = 120.0    # model seconds of each part
FPS = 10            # frames per second: 2 model s a frame, 0.2 m at the forward speed
DPI = 72
BODY_COLOR = (0, 90, 255)       # opaque and unique in the frame: tests find the robot by it
WALL_COLOR = (0, 0, 0)
_SONAR_DRAWN_M = 0.6             # length of the drawn sonar cone
_BAND_ALONG_M = (-0.5, 0.5)      # extent of the drawn band along the body


def read_trajectory(run_dir: Path) -> dict[str, np.ndarray]:
    """``trajectory.csv``'s columns as arrays; ``l4_active`` and ``learning`` -1 where empty."""
    with (Path(run_dir) / "trajectory.csv").open() as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = dict(zip(header, zip(*body))) if body else {h: () for h in header}
    out = {k: np.array(cols[k], float) for k in ("time_s", "x_m", "y_m", "heading_deg",
                                                 "d_left_m", "d_front_m", "d_right_m")}
    out["closest_sonar"] = np.array(cols["closest_sonar"], int)
    for k in ("l4_active", "learning"):
        out[k] = np.array([int(v) if v else -1 for v in cols[k]], int)
    out["move"], out["driven"] = np.array(cols["move"]), np.array(cols["driven"])
    return out


def frame_steps(time_s: np.ndarray) -> list[tuple[str, int]]:
    """(part title, trajectory row) of every frame: the first ``WINDOW_S`` s and the last (what
    of it is not already in the first), a frame every ``SPEED / FPS`` model seconds."""
    if time_s.size == 0:
        raise ValueError("the trajectory is empty")
    end, step = float(time_s[-1]), SPEED / FPS
    parts = [("learning", 0.0, min(WINDOW_S, end))]
    if end > WINDOW_S:
        parts.append(("learned", max(WINDOW_S, end - WINDOW_S), end))
    frames = []
    for title, t0, t1 in parts:
        for t in np.arange(t0, t1 + 1e-9, step):
            frames.append((f"{title}: {t0:.0f}-{t1:.0f} s",
                           int(np.searchsorted(time_s, t - 1e-9).clip(0, time_s.size - 1))))
    return frames


def _rotate(points: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    return points @ np.array([[c, s], [-s, c]]) + (x, y)


def _situations(summary: dict) -> dict[int, str]:
    return {e["index"]: e["situation"] for e in summary["learned"]
            if e["cluster"] == summary["follow"]}


def _figure(arena: Arena) -> tuple[Figure, object]:
    x0, y0, x1, y1 = arena.bounds()
    width, text = 8.0, 0.75        # inches: the figure's width, the text lines above the arena
    height = width * (y1 - y0 + 1) / (x1 - x0 + 1) + text
    fig = Figure(figsize=(width, height), dpi=DPI)
    ax = fig.add_axes((0.005, 0.005, 0.99, 0.99 - text / height))
    ax.set_aspect("equal")
    ax.set(xlim=(x0 - 0.5, x1 + 0.5), ylim=(y0 - 0.5, y1 + 0.5), xticks=[], yticks=[])
    for a, b, c, d in arena.walls.segments:
        ax.plot([a, c], [b, d], color=np.array(WALL_COLOR) / 255, lw=3, solid_capstyle="butt")
    return fig, ax


def animate_run(run_dir: str | Path, *, progress: bool = False) -> Path:
    """Write ``run_dir/animation.gif`` from the run's files; returns its path."""
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    arena = load_arena(run_dir / "arena.json")
    tr = read_trajectory(run_dir)
    follow = Side.parse(summary["follow"])
    d_follow = tr["d_left_m"] if follow == Side.LEFT else tr["d_right_m"]
    situation = _situations(summary)
    frames = frame_steps(tr["time_s"])
    fig, ax = _figure(arena)

    trail, = ax.plot([], [], color="tab:blue", lw=0.8)
    wedges = [Wedge((0, 0), 1, 0, 1, color=c, alpha=0.3, lw=0)
              for c in ("tab:green", "tab:orange", "tab:green")]     # right, front, left
    sonar = Wedge((0, 0), _SONAR_DRAWN_M, 0, 1, color="tab:purple", alpha=0.6, lw=0)
    band = Polygon(np.zeros((4, 2)), closed=True, color="tab:olive", alpha=0.35, lw=0)
    body = Polygon(np.zeros((4, 2)), closed=True, color=np.array(BODY_COLOR) / 255, zorder=5)
    nose, = ax.plot([], [], color="white", lw=2, zorder=6)
    for patch in (*wedges, sonar, band, body):
        ax.add_patch(patch)
    head = fig.text(0.01, 0.995, "", va="top", fontsize=10, family="monospace")
    learning_text = fig.text(0.99, 0.995, "", va="top", ha="right", fontsize=10,
                             color="tab:red", weight="bold")
    fig.text(0.01, 0.995 - 0.5 / fig.get_figheight(), "laser regions: green sides, orange front; "
             "purple: closest sonar; olive: 0.8-1.2 m band", va="top", fontsize=8, color="0.3")

    outline = np.array([(BODY_FRONT_M, BODY_WIDTH_M / 2), (BODY_FRONT_M, -BODY_WIDTH_M / 2),
                        (-BODY_REAR_M, -BODY_WIDTH_M / 2), (-BODY_REAR_M, BODY_WIDTH_M / 2)])
    sign = 1.0 if follow == Side.LEFT else -1.0       # +y is the robot's left
    (a, b), (near, far) = _BAND_ALONG_M, BAND_M
    band_local = np.array([(a, near), (b, near), (b, far), (a, far)]) * (1.0, sign)
    bearings = (LASER_FIRST_DEG, *REGION_BOUNDARIES_DEG, LASER_LAST_DEG)
    front_offset = summary["front_offset_m"]

    def draw(frame: tuple[str, int]) -> None:
        title, k = frame
        x, y, heading_deg = tr["x_m"][k], tr["y_m"][k], tr["heading_deg"][k]
        h = np.radians(heading_deg)
        start = next(i for t, i in frames if t == title)
        trail.set_data(tr["x_m"][start:k + 1], tr["y_m"][start:k + 1])
        body.set_xy(_rotate(outline, x, y, h))
        nose.set_data(*_rotate(np.array([(0.0, 0.0), (BODY_FRONT_M, 0.0)]), x, y, h).T)
        band.set_xy(_rotate(band_local, x, y, h))
        laser = _rotate(np.array([(LASER_X_M, 0.0)]), x, y, h)[0]
        ranges = (tr["d_right_m"][k], min(tr["d_front_m"][k], D_MAX_M) + front_offset,
                  tr["d_left_m"][k])
        for i, (wedge, r) in enumerate(zip(wedges, ranges)):
            wedge.set(center=laser, radius=r, theta1=heading_deg + bearings[i],
                      theta2=heading_deg + bearings[i + 1])
        sx, sy, sh = SONAR_POSES[tr["closest_sonar"][k]]
        sonar.set(center=_rotate(np.array([(sx, sy)]), x, y, h)[0],
                  theta1=heading_deg + sh - SONAR_CONE_DEG / 2,
                  theta2=heading_deg + sh + SONAR_CONE_DEG / 2)
        move, driven = tr["move"][k], tr["driven"][k]
        j = tr["l4_active"][k]
        neuron = ("-" if j == -1 and tr["learning"][k] == -1 else "none" if j == -1
                  else f"{j} ({situation.get(j, '?')})")
        head.set_text(f"{summary['arena']}-{summary['backend']}  {title}  t = "
                      f"{tr['time_s'][k]:6.1f} s\nmove {move}"
                      + (f" (driven {driven})" if driven != move else "")
                      + f"  d{follow.name.lower()} {d_follow[k]:.2f} m  "
                      f"layer-4 neuron {neuron}")
        learning_text.set_text("learning movement" if tr["learning"][k] == 1 else "")

    anim = FuncAnimation(fig, draw, frames=frames, init_func=lambda: None, cache_frame_data=False)
    path = run_dir / page.ANIMATION
    with tqdm(total=len(frames), disable=not progress, unit="frame", desc="animation") as bar:
        anim.save(path, writer=PillowWriter(fps=FPS), dpi=DPI,
                  progress_callback=lambda i, n: bar.update(1))
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim.output.animate",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a run's folder, e.g. out/sim/exp1-golden")
    run = ap.parse_args(argv).run
    gif = animate_run(run, progress=True)
    print(f"{gif} ({gif.stat().st_size / 1e6:.1f} MB); {page.write_page(run)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
