"""A run's files, in ``<out>/<arena>-<backend>/``: ``summary.json``, ``trajectory.csv``, plots.

``trajectory.csv`` has one row per physics step: ``time_s, x_m, y_m, heading_deg`` (wrapped to
[-180, 180)), ``move`` (the controller's command, ``Move.label``), ``driven`` (what the wheels
drove: ``move`` less what the safety limiter vetoed, ``sim.world.limiter``), the three laser region
minima ``d_left_m, d_front_m, d_right_m``, ``closest_sonar``, and after the controller's ticks of
the step ``l4_active`` (the follow side's active layer-4 neuron, its index in the cluster; -1:
none) and ``learning`` (1 while a learning movement drives the motor), both empty for a backend
that does not report them (``sim.probe``). ``episodes.csv`` has one row
per TD update of a layer-4 -> layer-5 efficacy in this run (Sec. III-F, one per learning epoch;
a network that continues an earlier run, as exp2 continues exp1's, also logged that run's,
which are left out): when (s from the run's start), which layer-4 neuron and the situation it
stands for (orientation I/J/K, front D/E, side A-C or F-H), the movement, the epoch,
the reward r and the ASE after the update, and what the robot sensed then (closest sonar, the
distance to the wall, the front distance, heading). The controller plots are drawn when the
controller's stats hold what they need ("learned", "ase_log", "network"). ``arena.json`` is the
room in the arena file format (``sim.world.arena``), so that the run's files alone redraw it.
Then the animation (``sim.output.animate``, unless ``animate=False``) and the run's page
``index.html`` (``sim.output.page``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from model.frame import Move
from sim.output import animate as animation
from sim.output import page, plots
from sim.world.arena import Arena
from sim.loop import RunResult

__all__ = ["write_run"]

_HEADER = ("time_s,x_m,y_m,heading_deg,move,driven,d_left_m,d_front_m,d_right_m,closest_sonar,"
           "l4_active,learning\n")


def write_run(result: RunResult, out: str | Path, *, animate: bool = True) -> Path:
    """Write the run's files under ``out`` and return the run's directory."""
    run_dir = Path(out) / f"{result.arena.name}-{result.backend}"
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "summary.json").write_text(json.dumps(result.summary(), indent=2) + "\n")
    _write_arena(result.arena, run_dir / "arena.json")
    _write_trajectory(result, run_dir / "trajectory.csv")
    if "reward" in (result.stats.get("ase_log") or [{}])[0]:
        _write_episodes(result, run_dir / "episodes.csv")
    plots.plot_proximity(result.time_s, result.d_follow, follow=result.arena.follow,
                         path=run_dir / "proximity.png")
    plots.plot_path(result.arena, result.x, result.y, path=run_dir / "path.png")
    _controller_plots(result.stats, result.arena.follow.name.lower(), run_dir)
    if animate:
        animation.animate_run(run_dir)
    else:                                   # not an earlier run's
        (run_dir / page.ANIMATION).unlink(missing_ok=True)
    page.write_page(run_dir)
    return run_dir


def _write_arena(arena: Arena, path: Path) -> None:
    x, y, heading = arena.start
    path.write_text(json.dumps({
        "description": arena.description,
        "walls": arena.walls.segments.tolist(),
        "start": {"x": x, "y": y, "heading_deg": float(np.degrees(heading))},
        "follow": arena.follow.name.lower(),
        "regions": {name: list(box) for name, box in arena.regions.items()}}, indent=1) + "\n")


def _write_trajectory(result: RunResult, path: Path) -> None:
    labels = {code: Move(int(code)).label for code in range(8)}
    heading = (np.degrees(result.heading_rad) + 180.0) % 360.0 - 180.0
    with path.open("w") as f:
        f.write(_HEADER)
        columns = (result.time_s, result.x, result.y, heading, result.move, result.driven,
                   result.d_left, result.d_front, result.d_right, result.closest_sonar)
        probe = (result.l4_learning.tolist() if result.l4_learning is not None
                 else [("", "")] * result.steps)
        for row, (active, learning) in zip(zip(*(c.tolist() for c in columns)), probe):
            f.write(f"{row[0]:.3f},{row[1]:.4f},{row[2]:.4f},{row[3]:.2f},{labels[row[4]]},"
                    f"{labels[row[5]]},{row[6]:.4f},{row[7]:.4f},{row[8]:.4f},{row[9]},"
                    f"{active},{learning}\n")


def _write_episodes(result: RunResult, path: Path) -> None:
    heading = (np.degrees(result.heading_rad) + 180.0) % 360.0 - 180.0
    with path.open("w") as f:
        f.write("time_s,cluster,index,situation,movement,epoch,reward,ase_na,"
                "closest_sonar,d_wall_m,d_front_m,heading_deg\n")
        for e in result.stats["ase_log"]:
            tick = e["tick"] - result.start_tick    # this run's updates, timed from its start
            if tick < 0:
                continue
            k = min(tick // result.period_ms, result.steps - 1)
            f.write(f"{tick / 1000:.3f},{e['cluster']},{e['index']},{e['situation']},"
                    f"{e['movement']},{e['epoch']},{e['reward']:.4f},{e['ase']:.4f},"
                    f"{result.closest_sonar[k]},{result.d_follow[k]:.4f},{result.d_front[k]:.4f},"
                    f"{heading[k]:.2f}\n")


def _controller_plots(stats: dict, follow: str, run_dir: Path) -> None:
    """Figs. 20/26, 21 and 23/27 for the follow-side cluster, from what the stats hold."""
    if "learned" in stats:
        plots.plot_learned_ase(stats, cluster=follow, path=run_dir / "learned_ase.png")
    if stats.get("ase_log"):
        # Fig. 21 shows one neuron; take the follow-side one with the most logged updates.
        entries = [e["index"] for e in stats["ase_log"] if e["cluster"] == follow]
        if entries:
            index = max(set(entries), key=lambda i: (entries.count(i), -i))
            plots.plot_ase_epochs(stats, cluster=follow, index=index,
                                  path=run_dir / "ase_epochs.png")
    if "network" in stats:
        plots.plot_network(stats, path=run_dir / "network.png")
