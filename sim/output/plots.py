"""Plots of a run (PNG, drawn on matplotlib's Agg canvas through ``Figure``, no pyplot state).

From the trajectory: the proximity to the wall over time with the 0.8-1.2 m band (Figs. 22, 25)
and the path in the arena (Figs. 19, 24, 28). From the controller's ``stats()`` dict: the learned
ASE of each layer-4 neuron (Figs. 20, 26), one neuron's ASE over the learning epochs (Fig. 21)
and the grown network (Figs. 23, 27). Each function writes ``path`` and returns it.

The stats format (``model/controller.py``)::

    layer_counts: {"l2_left": n, "l2_right": n, "l3_left": n, "l3_right": n,
                   "l4_left": {"connected": n, "fired": n, "completed": n}, "l4_right": {...}}
    learned: [{"cluster": "left"|"right", "index": i, "move": "forward+left",
               "ase": [f, l, r], "cut": [bool, bool, bool], "complete": bool}, ...]
    ase_log: [{"tick": t, "cluster": c, "index": i, "movement": "forward"|"left"|"right",
               "epoch": 1..3, "ase": a}, ...]
    network: {"l2": [{"cluster": c, "index": i, "front": "D"|"E", "side": "A".."H"}, ...],
              "l3": [{"cluster": c, "index": i, "orient": "I"|"J"|"K", "l2": j}, ...]}

Every ``index`` counts neurons within their layer and cluster from 0; ``l3[...]["l2"]`` is the
index of a layer-2 neuron of the same cluster; layer-3 neuron k of a cluster feeds layer-4 neuron
k of that cluster (each layer-3 neuron "connected to its nearest geographical neighbor in
layer 4").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from model.frame import Side
from sim.metrics import BAND_M
from sim.world.arena import Arena

__all__ = ["plot_proximity", "plot_path", "plot_learned_ase", "plot_ase_epochs", "plot_network"]

_MOVEMENTS = ("forward", "left", "right")                  # order of "ase" and "cut"
_MARKERS = {"forward": "+", "left": "o", "right": "x"}      # Fig. 20
_LINES = {"forward": "-", "left": "--", "right": ":"}       # Fig. 21
_CLUSTERS = ("left", "right")


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def _cluster(cluster: str) -> str:
    if cluster not in _CLUSTERS:
        raise ValueError(f"cluster must be 'left' or 'right', not {cluster!r}")
    return cluster


def plot_proximity(time_s: np.ndarray, distance_m: np.ndarray, *, follow: Side, path: str | Path,
                   title: str = "") -> Path:
    """Distance to the wall on the follow side over time, with the target band (Figs. 22, 25)."""
    side = Side.parse(follow).name.lower()
    fig = Figure(figsize=(9, 3.2), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(time_s, distance_m, lw=0.6, color="tab:blue")
    for level in BAND_M:
        ax.axhline(level, color="k", lw=0.8)
    ax.set(xlim=(0, float(time_s[-1]) if len(time_s) else 1.0), ylim=(0, 2.1), xlabel="time (s)",
           ylabel=f"d{side} (m)", title=title or f"Follow-on-the-{side}-side proximity")
    return _save(fig, path)


def plot_path(arena: Arena, x: np.ndarray, y: np.ndarray, *, path: str | Path,
              title: str = "") -> Path:
    """The robot's path among the arena's walls, start point marked SP (Figs. 19, 24, 28)."""
    x_min, y_min, x_max, y_max = arena.bounds()
    height = 7 * (y_max - y_min + 1) / (x_max - x_min + 1) + 0.6
    fig = Figure(figsize=(7, height), layout="constrained")
    ax = fig.add_subplot()
    for x1, y1, x2, y2 in arena.walls.segments:
        ax.plot([x1, x2], [y1, y2], color="k", lw=2.5, solid_capstyle="butt")
    ax.plot(x, y, lw=0.6, color="tab:blue")
    ax.plot(arena.start[0], arena.start[1], "o", color="tab:red")
    ax.annotate("SP", arena.start[:2], xytext=(6, 6), textcoords="offset points", color="tab:red")
    ax.set_aspect("equal")
    ax.set(xlim=(x_min - 0.5, x_max + 0.5), ylim=(y_min - 0.5, y_max + 0.5), xlabel="x (m)",
           ylabel="y (m)", title=title or f"{arena.name}: follow {arena.follow.name.lower()}")
    return _save(fig, path)


def plot_learned_ase(stats: dict, *, cluster: str, path: str | Path) -> Path:
    """Learned ASE from each layer-4 neuron of ``cluster`` to the forward (+), left (o) and right
    (x) layer-5 neurons (Figs. 20, 26); cut connections and neurons still learning not shown."""
    cluster = _cluster(cluster)
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    for m, movement in enumerate(_MOVEMENTS):
        pts = [(n["index"], n["ase"][m]) for n in stats["learned"]
               if n["cluster"] == cluster and n["complete"] and not n["cut"][m]]
        if pts:
            ax.plot(*zip(*pts), _MARKERS[movement], ls="none", ms=8, mfc="none", label=movement)
    ax.set(xlabel=f"layer-4 neuron ({cluster} cluster)", ylabel="ASE (nA)",
           title=f"Learned ASE, follow-on-the-{cluster}-side cluster")
    if ax.has_data():
        ax.legend()
    return _save(fig, path)


def plot_ase_epochs(stats: dict, *, cluster: str, index: int, path: str | Path) -> Path:
    """ASE of one layer-4 neuron's three connections over the learning epochs (Fig. 21): forward
    solid, left dashed, right dotted."""
    cluster = _cluster(cluster)
    log = [e for e in stats["ase_log"] if e["cluster"] == cluster and e["index"] == index]
    if not log:
        raise ValueError(f"ase_log has no entry for layer-4 neuron {index} "
                         f"of the {cluster} cluster")
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for movement in _MOVEMENTS:
        pts = sorted((e["epoch"], e["ase"]) for e in log if e["movement"] == movement)
        if pts:
            ax.plot(*zip(*pts), _LINES[movement], marker=".", color="k", label=movement)
    ax.set(xlabel="learning epoch", ylabel="ASE (nA)", xticks=[1, 2, 3],
           title=f"ASE of layer-4 neuron {index} ({cluster} cluster)")
    ax.legend()
    return _save(fig, path)


def plot_network(stats: dict, *, path: str | Path, title: str = "Self-organised SNN") -> Path:
    """The grown network, layer 1 (left) to layer 5 (right), left cluster above the right one
    (Figs. 23, 27). Layer-4 neurons that fired are filled; their edges to layer 5 are the
    connections not cut."""
    net, counts = stats["network"], stats["layer_counts"]
    pos: dict[tuple, tuple[float, float]] = {}
    edges: list[tuple[tuple, tuple]] = []

    def column(layer: int, keys: list[tuple]) -> None:
        for i, key in enumerate(keys):
            pos[key] = (layer, 1.0 - (i + 0.5) / max(len(keys), 1))

    column(1, [("l1", c) for c in "ABCDEFGHIJKLM"])

    def by_cluster(n: dict) -> tuple[int, int]:
        return _CLUSTERS.index(n["cluster"]), n["index"]

    l2 = sorted(net["l2"], key=by_cluster)
    column(2, [("l2", n["cluster"], n["index"]) for n in l2])
    for n in l2:
        key = ("l2", n["cluster"], n["index"])
        edges += [(("l1", n["front"]), key), (("l1", n["side"]), key)]
    l3 = sorted(net["l3"], key=by_cluster)
    column(3, [("l3", n["cluster"], n["index"]) for n in l3])
    for n in l3:
        key, source = ("l3", n["cluster"], n["index"]), ("l2", n["cluster"], n["l2"])
        if source not in pos:
            raise ValueError(f"layer-3 neuron {n['index']} ({n['cluster']}) names layer-2 neuron "
                             f"{n['l2']}, which is not in the network")
        edges += [(("l1", n["orient"]), key), (source, key)]
    l4_keys = [("l4", c, i) for c in _CLUSTERS for i in range(counts[f"l4_{c}"]["connected"])]
    column(4, l4_keys)
    for c, decision in zip(_CLUSTERS, "LM"):
        for n in (n for n in l3 if n["cluster"] == c):
            target = ("l4", c, n["index"])
            if target in pos:
                edges += [(("l3", c, n["index"]), target), (("l1", decision), target)]
    column(5, [("l5", m) for m in _MOVEMENTS])
    fired = set()
    for n in stats["learned"]:
        key = ("l4", n["cluster"], n["index"])
        if key in pos:
            fired.add(key)
            edges += [(key, ("l5", m)) for m, cut in zip(_MOVEMENTS, n["cut"]) if not cut]

    fig = Figure(figsize=(9, 8), layout="constrained")
    ax = fig.add_subplot()
    for a, b in edges:
        (x1, y1), (x2, y2) = pos[a], pos[b]
        ax.plot([x1, x2], [y1, y2], color="0.6", lw=0.5, zorder=1)
    for key, (x, y) in pos.items():
        filled = key[0] != "l4" or key in fired
        ax.scatter([x], [y], s=60, zorder=2, edgecolors="k",
                   c=["tab:orange" if filled else "white"])
        if key[0] in ("l1", "l5"):
            ax.annotate(key[1], (x, y), xytext=(-14 if key[0] == "l1" else 8, -3),
                        textcoords="offset points", fontsize=8)
    ax.set(xticks=[1, 2, 3, 4, 5], xticklabels=[f"layer {i}" for i in range(1, 6)], yticks=[],
           xlim=(0.6, 5.4), ylim=(-0.02, 1.02), title=title)
    return _save(fig, path)
