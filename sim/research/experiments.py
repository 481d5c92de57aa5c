"""`make experiments`: the paper's sequence of experiments (Sec. V) and docs/results.md.

exp1 follows the wall on the right with a new network; exp2 follows on the left with the
network exp1 grew and learned (the paper keeps the connectivity); exp3, the room with two
cul-de-sacs, starts a new network. Each run writes its files and its page under
out/experiments/<name>-<backend>/ (``sim.output.files``, ``sim.output.page``), and
out/experiments/index.html links the pages; the table of our figures beside the paper's goes to
docs/results.md."""

from __future__ import annotations

import argparse
import html
from pathlib import Path

from model.controller import make_controller
from model.params import DEFAULT, ControllerParams
from sim.backends.oracle import REFERENCES, make_oracle
from sim.loop import run_experiment
from sim.output.files import write_run
from sim.output.paper import PAPER
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S
from sim.world.sensors import Sensors


def run_all(backend: str, duration_s: float, seed: int, out: Path, progress: bool = True, *,
            params: ControllerParams = DEFAULT, sensors: Sensors | None = None,
            forward_speed: float = FORWARD_SPEED_M_S, turn_rate: float = TURN_RATE_RAD_S,
            limiter: bool = True, animate: bool = True) -> dict:
    """The sequence's summaries by experiment name; ``backend`` "float", "golden" or a rule-based
    reference of `sim.backends.oracle`; each run's files under ``out``; ``limiter`` as
    ``sim.loop.run_experiment`` takes it; ``animate``: each run's animation made
    (`sim.output.files.write_run`)."""
    results = {}
    make = make_oracle if backend in REFERENCES else make_controller
    shared = make(backend, seed=seed, params=params)
    for name, ctrl in (("exp1", shared), ("exp2", shared),
                       ("exp3", make(backend, seed=seed, params=params))):
        r = run_experiment(name, ctrl, duration_s=duration_s, seed=seed, progress=progress,
                           sensors=sensors, forward_speed=forward_speed, turn_rate=turn_rate,
                           limiter=limiter)
        write_run(r, out, animate=animate)
        results[name] = r.summary()
    return results


def _l4(s: dict, side: str) -> str:
    c = s["layer_counts"][f"l4_{side}"]
    return f"{c['fired']} fired, {c['completed']} completed ({side})"


def results_markdown(results: dict[str, dict[str, dict]], duration_s: float, seed: int) -> str:
    lines = ["# Results: the paper's experiments, reproduced", "",
             f"`make experiments` ({duration_s:.0f} s per experiment, seed {seed}); "
             "exp2 continues with exp1's network. Regenerate to update; numbers below are from "
             "the last run.", ""]
    for backend, runs in results.items():
        lines += [f"## Backend `{backend}`", "",
                  "| | exp1 (follow right) | paper | exp2 (follow left) | paper | exp3 (cul-de-sacs) | paper |",
                  "|---|---|---|---|---|---|---|"]
        e1, e2, e3 = runs["exp1"], runs["exp2"], runs["exp3"]
        c1, c2 = e1["layer_counts"], e2["layer_counts"]

        def row(label, f1, p1, f2, p2, f3, p3):
            lines.append(f"| {label} | {f1} | {p1} | {f2} | {p2} | {f3} | {p3} |")
        row("layer-2 neurons (left + right)", f"{c1['l2_left']} + {c1['l2_right']}",
            PAPER["exp1"]["l2"], f"{c2['l2_left']} + {c2['l2_right']}", PAPER["exp2"]["l2"],
            f"{e3['layer_counts']['l2_left']} + {e3['layer_counts']['l2_right']}", "-")
        row("layer-3 neurons (left, right)", f"{c1['l3_left'] + c1['l3_right']} "
            f"({c1['l3_left']}, {c1['l3_right']})", PAPER["exp1"]["l3"],
            f"{c2['l3_left'] + c2['l3_right']} ({c2['l3_left']}, {c2['l3_right']})",
            PAPER["exp2"]["l3"], str(e3["layer_counts"]["l3_left"] + e3["layer_counts"]["l3_right"]), "-")
        row("layer-4 follow-side cluster", _l4(e1, "right"), PAPER["exp1"]["l4"], _l4(e2, "left"),
            PAPER["exp2"]["l4"], _l4(e3, e3["follow"]), "-")
        row("in 0.8-1.2 m band, whole run", f"{e1['in_band_fraction']:.1%}", "",
            f"{e2['in_band_fraction']:.1%}", "", f"{e3['in_band_fraction']:.1%}", "")
        row("in band, last 500 s", f"{e1['in_band_fraction_last_500s']:.1%}", PAPER["exp1"]["band"],
            f"{e2['in_band_fraction_last_500s']:.1%}", PAPER["exp2"]["band"],
            f"{e3['in_band_fraction_last_500s']:.1%}", "-")
        row("collisions", e1["collisions"], "-", e2["collisions"], "-", e3["collisions"], "-")
        row("steps the safety limiter vetoed (last 500 s)", *(
            v for e in (e1, e2, e3) for v in (_vetoed(e), "-")))
        escapes = ", ".join(f"{k}: {'escaped' if v['escaped'] else 'entered' if v['entered'] else 'not entered'}"
                            for k, v in e3["regions"].items())
        row("cul-de-sacs", "-", "-", "-", "-", escapes or "-", PAPER["exp3"]["regions"])
        lines.append("")
        for name, s in runs.items():
            moves = {}
            for e in s["learned"]:
                if e["complete"] and e["cluster"] == s["follow"]:
                    moves[e["move"]] = moves.get(e["move"], 0) + 1
            lines.append(f"- {name}: learned movements of the {s['follow']} cluster: "
                         + (", ".join(f"{k} {v}" for k, v in sorted(moves.items())) or "none")
                         + f"; {_as_wanted(s['learned_as_wanted'])}"
                         + f"; plots in `out/experiments/{name}-{backend}/`.")
        lines.append("")
    lines += ["Paper (Sec. V): exp1 learned 2 forward, 4 left, 3 forward-left, 3 forward-right; "
              "exp2 2 forward, 4 right, 3 forward-left, 3 forward-right.", "",
              "How the band targets stand at other seeds (`make evaluate`), what the learning "
              "log shows and the rule-based references (`make sim BACKEND=oracle`, "
              "`oracle-snn`, `oracle-l4`): [learning.md](learning.md).", ""]
    return "\n".join(lines)


# docs/results.md from this heading on holds the figures over seeds (make evaluate, make ablate,
# make noise); make experiments regenerates the part above it and keeps this part as it is
ACROSS_SEEDS = "## Across seeds"


def keep_across_seeds(new: str, old: str) -> str:
    """``new`` (the regenerated page) followed by ``old``'s part from `ACROSS_SEEDS` on."""
    at = old.find(ACROSS_SEEDS)
    return new if at < 0 else new.rstrip("\n") + "\n\n" + old[at:]


def _vetoed(s: dict) -> str:
    lim = s["limiter"]
    return f"{lim['vetoed_steps']} ({lim['vetoed_steps_last_500s']})" if lim["on"] else "off"


def _as_wanted(w: dict) -> str:
    text = f"{w['as_wanted']} of {w['completed']} as the reward rules want (learning.md's table)"
    if w["differ"]:
        text += "; learned otherwise: " + ", ".join(
            f"{d['situation']} {d['move']} (wanted: {d['wanted']})" for d in w["differ"])
    return text


def write_index(out: Path, results: dict[str, dict[str, dict]]) -> Path:
    """``out/index.html``: a link to each run's page, with its time in the band (last 500 s)."""
    items = "".join(
        f"<li><a href='{html.escape(name)}-{html.escape(backend)}/index.html'>{html.escape(name)}"
        f"-{html.escape(backend)}</a>: in band {s['in_band_fraction_last_500s']:.1%} of the last "
        f"500 s, {s['collisions']} collisions</li>"
        for backend, runs in results.items() for name, s in runs.items())
    path = out / "index.html"
    path.write_text("<!doctype html><html><head><meta charset='utf-8'><title>make experiments"
                    f"</title></head><body><h1>The paper's experiments</h1><ul>{items}</ul>"
                    "</body></html>\n")
    return path


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", default="golden,float")
    ap.add_argument("--duration", type=float, default=1500.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/experiments"))
    ap.add_argument("--results", type=Path, default=Path("docs/results.md"))
    args = ap.parse_args(argv)
    results = {b: run_all(b, args.duration, args.seed, args.out) for b in args.backends.split(",")}
    old = args.results.read_text() if args.results.exists() else ""
    args.results.write_text(keep_across_seeds(results_markdown(results, args.duration, args.seed),
                                              old))
    index = write_index(args.out, results)
    print(f"wrote {args.results} and {args.out}/; the runs' pages: {index}")


if __name__ == "__main__":
    main()
