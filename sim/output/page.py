"""A run's page, ``<run>/index.html``: what the run measured and learned beside the paper, its
plots and animation embedded, links to its data files. Made from the run's files alone
(``summary.json`` and whatever plots, animation and tables are in the folder), so it can be
remade after any of them changes.

Sections: the measures (time in the 0.8-1.2 m band over the whole run and its last 500 s,
collisions, safety-limiter vetoes); the layers grown against the paper's counts (Sec. V,
``sim.output.paper``); the learned movements of the follow side's layer-4 neurons, each against the
movement the reward rules want in its situation (``sim.wanted``) and counted against the
paper's; the animation; every plot; the files.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from model.frame import Side
from sim.metrics import STALL_RADIUS_M, is_stall
from sim.output.paper import PAPER, PAPER_LEARNED
from sim.wanted import wanted_for

__all__ = ["write_page", "PLOT_CAPTIONS"]

ANIMATION = "animation.gif"
# what each plot of sim.output.files shows, and the paper's figure it reproduces
PLOT_CAPTIONS = {
    "proximity.png": "Distance to the wall on the follow side, with the 0.8-1.2 m band "
                     "(Figs. 22, 25).",
    "path.png": "The robot's path in the arena, SP the start (Figs. 19, 24, 28).",
    "learned_ase.png": "Learned ASE from each completed layer-4 neuron of the follow-side "
                       "cluster to the forward (+), left (o) and right (x) layer-5 neurons; cut "
                       "connections not shown (Figs. 20, 26).",
    "ase_epochs.png": "ASE of the follow-side layer-4 neuron with the most learning epochs, "
                      "over its epochs (Fig. 21).",
    "network.png": "The grown network, layer 1 to layer 5; layer-4 neurons that fired filled "
                   "(Figs. 23, 27).",
}
_FILE_NOTES = {
    "summary.json": "every measure, the layer counts and each layer-4 neuron's learned ASE",
    "trajectory.csv": "one row per physics step: pose, sensed distances, closest sonar, "
                      "command, what the wheels drove, active layer-4 neuron, learning flag",
    "episodes.csv": "one row per TD update: neuron, situation, movement, epoch, reward, ASE",
    "arena.json": "the room, in the arena file format",
}

_STYLE = ("body{font-family:sans-serif;max-width:1000px;margin:1em auto;padding:0 1em}"
          "table{border-collapse:collapse;margin:0.5em 0}"
          "td,th{border:1px solid #aaa;padding:2px 8px;text-align:left}"
          "img{max-width:100%}figure{margin:1em 0}.no{color:#b00}")


def _table(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _e(value) -> str:
    return html.escape(str(value))


def _all_round(s: dict) -> str:
    """The all-round band, "-" for a run written before it was measured."""
    v = s.get("in_band_fraction_last_500s_all_round")
    return "-" if v is None else f"{v:.1%}"


def _stay(s: dict) -> str:
    """The last 500 s's path and longest stay (`sim.metrics.longest_stay`); "-" for a summary
    without them."""
    if "longest_stay_last_500s_s" not in s:
        return "-"
    stall = " (a stall)" if is_stall(s["longest_stay_last_500s_s"]) else ""
    return f"{s['path_length_last_500s_m']:.1f} m, {s['longest_stay_last_500s_s']:.0f} s{stall}"


def _visit(visit: dict, model_seconds: float) -> str:
    """A region escaped, not entered, or entered and inside at the end (since when, if the
    summary has its visits: `sim.metrics.region_visit`)."""
    if visit["escaped"]:
        return "escaped"
    if not visit["entered"]:
        return "not entered"
    if not visit.get("visits_s"):
        return "entered"
    since = visit["visits_s"][-1][0]
    return f"entered at {since:.0f} s, inside for the last {model_seconds - since:.0f} s"


def _measures(s: dict) -> str:
    lim = s["limiter"]
    vetoes = (f"{lim['vetoed_steps']} steps ({lim['vetoed_steps_last_500s']} in the last 500 s)"
              if lim["on"] else "limiter off")
    paper = PAPER.get(s["arena"], {})
    rows = [["in the 0.8-1.2 m band, whole run", f"{s['in_band_fraction']:.1%}", "-"],
            ["in the band, last 500 s", f"{s['in_band_fraction_last_500s']:.1%}",
             _e(paper.get("band", "-"))],
            ["in the band all round (the wall behind the laser's field counted), last 500 s",
             _all_round(s), "-"],
            ["collisions", _e(s["collisions"]), _e(paper.get("collisions", "-"))],
            ["safety limiter vetoes", _e(vetoes), "-"],
            ["smallest clearance to a wall", f"{s['min_clearance_m']:.3f} m", "-"],
            ["path length", f"{s['path_length_m']:.1f} m", "-"],
            [f"last 500 s: path, longest stay within {STALL_RADIUS_M:g} m of one point",
             _stay(s), "-"]]
    for name, visit in s.get("regions", {}).items():
        rows.append([_e(name), _visit(visit, s["model_seconds"]), _e(paper.get("regions", "-"))])
    return _table(["", "this run", "paper (Sec. V)"], rows)


def _layers(s: dict) -> str:
    """The grown layers; "-" for what the backend does not count (the rule-based references)."""
    c, side = s["layer_counts"], s["follow"]
    paper = PAPER.get(s["arena"], {})

    def counted(keys: tuple[str, ...], text) -> str:
        return _e(text(*(c[k] for k in keys))) if all(k in c for k in keys) else "-"
    rows = [["layer 2 (left + right)", counted(("l2_left", "l2_right"), "{} + {}".format),
             _e(paper.get("l2", "-"))],
            ["layer 3 (left, right)", counted(("l3_left", "l3_right"),
                                              lambda a, b: f"{a + b} ({a} left, {b} right)"),
             _e(paper.get("l3", "-"))],
            [f"layer 4, {side} cluster", counted((f"l4_{side}",), lambda n: (
                f"{n['connected']} connected, {n['fired']} fired, {n['completed']} completed")),
             _e(paper.get("l4", "-"))]]
    return _table(["neurons grown", "this run", "paper (Sec. V)"], rows)


def _learned(s: dict) -> str:
    follow = Side.parse(s["follow"])
    neurons = sorted((e for e in s["learned"] if e["cluster"] == s["follow"]),
                     key=lambda e: e["index"])
    rows, counts = [], {}
    for e in neurons:
        situation = e.get("situation", "?")
        wanted = wanted_for(situation, follow).label if "?" not in situation else "?"
        if e["complete"]:
            counts[e["move"]] = counts.get(e["move"], 0) + 1
            learned, ok = e["move"], e["move"] == wanted
            verdict = "yes" if ok else "<span class='no'>no</span>"
        else:
            learned, verdict = "(still learning)", "-"
        rows.append([e["index"], _e(situation), _e(learned), _e(wanted), verdict,
                     " / ".join(f"{a:.1f}" for a in e["ase"]),
                     " / ".join(str(n) for n in e.get("epochs", ()))])
    w = s["learned_as_wanted"]
    text = (f"<p>{w['as_wanted']} of the {w['completed']} completed neurons learned the movement "
            f"the reward rules want in their situation (orientation I/J/K, front D/E, side "
            f"{'A-C' if follow == Side.LEFT else 'F-H'}; docs/learning.md).</p>")
    table = _table(["layer-4 neuron", "situation", "learned", "wanted", "as wanted",
                    "ASE forward / left / right (nA)", "epochs"], rows) if rows else \
        "<p>No layer-4 neuron of the follow side fired.</p>"
    paper = PAPER_LEARNED.get(s["arena"])
    moves = sorted(set(counts) | set(paper or {}))
    count_table = _table(["learned movement", "this run", "paper (Sec. V)"],
                         [[_e(m), counts.get(m, 0), paper.get(m, 0) if paper else "-"]
                          for m in moves]) if moves else ""
    return text + table + count_table


def write_page(run_dir: str | Path) -> Path:
    """Write ``run_dir/index.html`` from the run's files; returns its path."""
    run_dir = Path(run_dir)
    s = json.loads((run_dir / "summary.json").read_text())
    title = f"{s['arena']}-{s['backend']}"
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{_e(title)}</title>"
             f"<style>{_STYLE}</style></head><body>",
             f"<h1>{_e(title)}: follow on the {_e(s['follow'])}</h1>",
             f"<p>{s['model_seconds']:.0f} model s (seed {s['seed']}, backend {_e(s['backend'])}, "
             f"{s['forward_speed_m_s']} m/s forward, {s['turn_rate_rad_s']} rad/s turning) in "
             f"{s['wall_seconds']:.1f} s wall time.</p>",
             "<h2>Measures</h2>", _measures(s),
             "<h2>Layers grown</h2>", _layers(s),
             f"<h2>Learned movements, {_e(s['follow'])} cluster</h2>", _learned(s)]
    if (run_dir / ANIMATION).exists():
        parts += ["<h2>Animation</h2>",
                  f"<figure><img src='{ANIMATION}' alt='animation of the run'><figcaption>The "
                  "first 120 s (learning) and the last 120 s (learned) at 20x: the body and "
                  "heading, the three laser regions (each drawn to its minimum), the closest "
                  "sonar, the 0.8-1.2 m band on the follow side, the movement (red while a "
                  "learning movement runs) and the active layer-4 neuron of the follow side."
                  "</figcaption></figure>"]
    plots = sorted(run_dir.glob("*.png"), key=lambda p: (list(PLOT_CAPTIONS).index(p.name)
                                                        if p.name in PLOT_CAPTIONS else 99, p.name))
    if plots:
        parts.append("<h2>Plots</h2>")
        parts += [f"<figure><img src='{_e(p.name)}' alt='{_e(p.stem)}'><figcaption>"
                  f"{_e(PLOT_CAPTIONS.get(p.name, p.name))}</figcaption></figure>" for p in plots]
    files = sorted(p for p in run_dir.iterdir() if p.suffix in (".csv", ".json"))
    parts.append("<h2>Files</h2><ul>")
    parts += [f"<li><a href='{_e(p.name)}'>{_e(p.name)}</a> ({p.stat().st_size / 1e3:.0f} kB)"
              + (f": {_e(_FILE_NOTES[p.name])}" if p.name in _FILE_NOTES else "") + "</li>"
              for p in files]
    parts.append("</ul></body></html>")
    path = run_dir / "index.html"
    path.write_text("\n".join(parts) + "\n")
    return path

