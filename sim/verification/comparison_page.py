"""`make compare`: golden model against RTL and float reference, and the paper's figures, in
out/compare/ with an index.html.

1. ``traces``: a short closed-loop exp1 run with the golden model and the Verilated RTL side by
   side, one tick at a time, and the float reference fed the same frames; after every tick the
   gated spikes of all neurons, the membranes of selected neurons, y of selected synapse
   terminals and every ASE are read from the golden and float states and through the RTL's
   readback port. Membranes and terminals are plotted by `sim.verification.trace_plots` (the whole
   run beside 2 s and 50 ms around a spike, golden line, RTL or float markers, the difference in a
   panel of its own); the ASE on shared axes with the largest difference printed in each panel.
2. ``float_error``: golden (fixed point) against the float reference on `model.golden_vs_float`'s
   varied frames: the largest |golden - float| of each state variable every 100 ticks, while both
   networks have grown the same neurons (the measure of `model.golden_vs_float`).
3. the paper's figures as reproduced: the ISI curves and selectivity of `make curves` (computed
   here if out/curves/ is missing) and the plots of a 1500 s RTL run of exp1 (``make cosim``'s,
   else a run made here), beside the values the paper reports.
"""

from __future__ import annotations

import argparse
import html
import json
import shutil
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from model import topology as T
from model.controller import FloatController, GoldenController
from model.fixed import F_ASE, F_MEM, ONE
from model.frame import Move
from model.golden_vs_float import varied_frames
from model.params import SYNAPSE_CLASS_NAMES
from sim.output.paper import PAPER, PAPER_LEARNED
from sim.verification.trace_plots import plot_trace_pairs

__all__ = ["Traces", "traces", "float_error", "main"]

# what the trace run records: exp1 follows the right wall, so the right-hand neurons
NEURONS = {"D": 0, "E": 1, "F": 5, "G": 6, "H": 7, "L": 11, "M": 12,
           "L2 right 0": T.L2_BASE[1], "L3 right 0": T.L3_BASE[1], "L4 right 0": T.L4_BASE[1],
           "L5 forward": T.L5_BASE, "L5 left": T.L5_BASE + 1, "L5 right": T.L5_BASE + 2}
TERMINALS = (0, 1, 5, 6, 7, 11, 12, T.T_GATE, T.T_GATE + 1, T.T_L5 + T.N_L3)

# Paper values (Sec. III, Sec. V) for the page: the ISI ranges each layer-1 neuron is built to
# respond to, and the exp1 results
PAPER_SELECTIVITY = {"D": "< 178", "E": ">= 178", "A": "< 178", "B": "178-182", "C": "> 182",
                     "F": "< 178", "G": "178-182", "H": "> 182", "I": "< 178", "J": "178-182",
                     "K": "> 182", "L": "160", "M": "200"}
PAPER_EXP1_LEARNED = ", ".join(f"{k} {v}" for k, v in sorted(PAPER_LEARNED["exp1"].items()))


class Traces:
    """Per-tick records of both controllers (arrays over ticks)."""

    def __init__(self):
        self.rows: dict[str, dict[str, list]] = {"golden": {}, "rtl": {}, "float": {}}

    def add(self, who: str, values: dict[str, np.ndarray]) -> None:
        for k, v in values.items():
            self.rows[who].setdefault(k, []).append(np.asarray(v).copy())

    def array(self, who: str, key: str) -> np.ndarray:
        return np.array(self.rows[who][key])


class _Recorder:
    """A loop controller running golden and RTL one tick at a time, recording both, and the
    float reference on the same frames (membranes in mV, y)."""

    backend = "rtl"

    def __init__(self, seed: int):
        from hdl.verilated.build import DEFAULT_DESIGN
        from hdl.verilated.rtl import RtlController
        self.golden = GoldenController(seed=seed)
        self.rtl = RtlController(design=replace(DEFAULT_DESIGN, seed=seed))
        self.float = FloatController(seed=seed)
        self.traces = Traces()
        n, t = list(NEURONS.values()), list(TERMINALS)
        jm = [(j, m) for j in range(T.N_L4) for m in range(3)]
        self._items = ([("spk_out", i) for i in range(T.N_NEURONS)] + [("nv", i) for i in n]
                       + [("ty", i) for i in t] + [("ase", j << 2 | m) for j, m in jm])
        self._split = np.cumsum([T.N_NEURONS, len(n), len(t)])
        self._n, self._t = n, t

    def run(self, frame, n_ticks: int) -> Move:
        g, r = self.golden, self.rtl
        for _ in range(n_ticks):
            gm = g.run(frame, 1)
            rm = r.run(frame, 1)
            self.float.run(frame, 1)
            F = self.float.state
            self.traces.add("float", {"spk": F.spk_out, "nv": F.nv[self._n], "ty": F.ty[self._t]})
            S = g.state
            self.traces.add("golden", {"spk": S.spk_out, "nv": S.nv[self._n], "ty": S.ty[self._t],
                                       "ase": S.ase.reshape(-1), "motor": int(gm)})
            vals = r.readback(self._items)
            spk, nv, ty, ase = np.split(vals, self._split)
            self.traces.add("rtl", {"spk": spk, "nv": nv, "ty": ty, "ase": ase, "motor": int(rm)})
        return rm

    def stats(self) -> dict:
        return self.rtl.stats()


def traces(seconds: float, seed: int) -> Traces:
    from sim.loop import run_experiment
    rec = _Recorder(seed)
    run_experiment("exp1", rec, duration_s=seconds, seed=seed)
    return rec.traces


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_traces(tr: Traces, out: Path) -> dict[str, str]:
    """The trace figures; returns {file: one-line explanation}."""
    plt = _plt()
    made = {}
    t = np.arange(1, len(tr.rows["golden"]["spk"]) + 1) / 1000.0
    diff = {k: int(np.abs(tr.array("rtl", k) - tr.array("golden", k)).max())
            for k in ("spk", "nv", "ty", "ase", "motor")}

    fig, axes = plt.subplots(2, 1, figsize=(11, 8), sharex=True, sharey=True)
    for ax, who, color in zip(axes, ("golden", "rtl"), ("k", "tab:red")):
        spk = tr.array(who, "spk")
        tick, neuron = np.nonzero(spk)
        ax.scatter(t[tick], neuron, s=20, c=color, marker="|", linewidths=0.8)
        for _, base, _ in T.CLUSTERS:
            ax.axhline(base - 0.5, color="0.85", lw=0.5)
        ax.axhline(T.L5_BASE - 0.5, color="0.85", lw=0.5)
        ax.set_ylabel("neuron index")
        ax.set_title(f"{who}: gated spikes (spk_out) of all 100 neurons")
    axes[-1].set_xlabel("model time (s)")
    fig.suptitle(f"exp1 closed loop, golden vs RTL; spikes differing in "
                 f"{int((tr.array('rtl', 'spk') != tr.array('golden', 'spk')).sum())} places")
    fig.tight_layout()
    fig.savefig(out / "raster.png", dpi=110)
    plt.close(fig)
    made["raster.png"] = ("spike rasters (gated spikes, every neuron, every tick) of the golden "
                          "model and the RTL, same axes")

    def panels(g, r, labels, scale, ylabel, fname, title, line):
        g, r = g * scale, r * scale
        n = g.shape[1]
        cols = 2
        rows = -(-n // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(12, 1.9 * rows), sharex=True,
                                 squeeze=False)
        for i in range(rows * cols):
            ax = axes.flat[i]
            if i >= n:
                ax.axis("off")
                continue
            step = max(1, len(t) // 4000)
            ax.plot(t, g[:, i], "k-", lw=0.7, label="golden")
            ax.plot(t[::step], r[::step, i], "r.", ms=1.5, label="RTL")
            d = np.abs(g[:, i] - r[:, i]).max()
            ax.set_title(f"{labels[i]}  (max |RTL - golden| = {d:g})", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_ylabel(ylabel, fontsize=7)
        axes.flat[0].legend(fontsize=7, loc="upper right")
        for ax in axes[-1]:
            ax.set_xlabel("model time (s)", fontsize=8)
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        made[fname] = line

    made.update(plot_membranes_and_terminals(tr, out, "rtl"))
    ase_g, ase_r = tr.array("golden", "ase"), tr.array("rtl", "ase")
    used = [i for i in range(ase_g.shape[1]) if np.any(ase_g[:, i]) or np.any(ase_r[:, i])]
    if used:
        labels = [f"L4 {i // 3} -> {T.L5_NAMES[i % 3]}" for i in used]
        panels(ase_g[:, used], ase_r[:, used], labels, 2.0 ** -F_ASE, "ASE (nA)", "ase.png",
               "layer-4 -> layer-5 ASE (UQ8.16 nA), golden vs RTL",
               f"ASE of the {len(used)} layer-4 -> layer-5 connections made in the run")
    (out / "trace_differences.json").write_text(json.dumps(diff, indent=1) + "\n")
    return made


def plot_membranes_and_terminals(tr: Traces, out: Path, other: str) -> dict[str, str]:
    """Membranes and terminal y of golden against ``other`` ("rtl" or "float"), by
    `sim.verification.trace_plots`: the whole run beside 2 s and 50 ms around a spike (the neuron's
    own, or for a terminal a step of y: a presynaptic spike arriving), the difference below each.
    Against the float reference the membranes are in mV (the golden's normalised membrane times
    its class's R x ASE), against the RTL in the fixed-point format's normalised units."""
    t = np.arange(1, len(tr.rows["golden"]["spk"]) + 1) / 1000.0
    neurons, tb = list(NEURONS.values()), T.static_tables()
    spikes = tr.array("golden", "spk")[:, neurons]
    nv_g, nv_o = tr.array("golden", "nv") * 2.0 ** -F_MEM, tr.array(other, "nv")
    ty_g, ty_o = tr.array("golden", "ty") / ONE, tr.array(other, "ty")
    if other == "float":
        nv_g = nv_g * _unit_mv(FloatController())[tb["n_cls"][neurons]]
        unit, nv_fmt, ty_fmt, who, names = "mV", "", "", "float reference", ("golden", "float")
    else:
        nv_o, ty_o = nv_o * 2.0 ** -F_MEM, ty_o / ONE
        unit, nv_fmt, ty_fmt = "u (norm.)", " (UQ7.30, normalised)", " (UQ0.26)"
        who, names = "RTL", ("golden", "RTL")
    steps = np.vstack([np.zeros((1, ty_g.shape[1]), bool), np.diff(ty_g, axis=0) > 0])
    suffix = "" if other == "rtl" else "_float"
    plot_trace_pairs(t, nv_g, nv_o, spikes, labels=list(NEURONS), names=names, ylabel=unit,
                     title=f"membrane potentials{nv_fmt}, golden vs {who}",
                     path=out / f"membrane{suffix}.png")
    plot_trace_pairs(t, ty_g, ty_o, steps, labels=[
        f"terminal {k} ({SYNAPSE_CLASS_NAMES[tb['t_cls'][k]]})" for k in TERMINALS],
        names=names, ylabel="y", title=f"synapse terminals: y{ty_fmt}, golden vs {who}",
        path=out / f"synapse{suffix}.png")
    return {f"membrane{suffix}.png": f"membrane potentials of 13 neurons (layer-1 front and "
                                     f"right-side, L, M, the first right-hand layer-2/3/4 "
                                     f"neurons, the three layer-5 neurons), golden vs {who}: the "
                                     f"whole run, 2 s and 50 ms around one of the neuron's "
                                     f"spikes",
            f"synapse{suffix}.png": f"synaptic efficacy y of 10 terminals (receptor, decision "
                                    f"gate and a layer-5 terminal), golden vs {who}: the whole "
                                    f"run, 2 s and 50 ms around a presynaptic spike"}


def _unit_mv(fl: FloatController) -> np.ndarray:
    """mV of a normalised membrane of 1 per synapse class: R x ASE (R alone for layer 5, whose
    ASE is learned)."""
    return np.array([fl.params.neuron.r_in_mohm * (1.0 if c.name == "layer5" else c.ase_na)
                     for c in fl.params.synapses])


def float_error(seconds: float, seed: int, every: int = 100) -> dict[str, np.ndarray]:
    """Largest |golden - float| of each state variable every `every` ticks (NaN while the two
    networks differ in shape), on `model.golden_vs_float.varied_frames`."""
    fl, go = FloatController(seed=seed), GoldenController(seed=seed)
    unit_mv = _unit_mv(fl)
    keys = ("synapse x", "synapse y", "synapse U1", "membrane (mV)", "ASE (nA)", "r(S) prev",
            "V(S) prev")
    rows: dict[str, list] = {k: [] for k in keys + ("t",)}
    t = 0
    for frame, n in varied_frames(seconds, seed):
        while n > 0:
            k = min(n, every)
            fl.run_trace(frame, k)
            go.run_trace(frame, k)
            n -= k
            t += k
            rows["t"].append(t / 1000.0)
            e = dict.fromkeys(keys, np.nan)
            if (np.array_equal(fl.state.n_live, go.state.n_live)
                    and np.array_equal(fl.state.n_in, go.state.n_in)):
                r = go.real()
                live = go.state.t_live.astype(bool)
                for key, a, b in (("synapse x", fl.state.tx, r["x"]),
                                  ("synapse y", fl.state.ty, r["y"]),
                                  ("synapse U1", fl.state.tu, r["u"])):
                    e[key] = float(np.abs(a - b)[live].max())
                nl = go.state.n_live.astype(bool)
                mem_g = go.state.nv / 2.0 ** F_MEM * unit_mv[go.state.n_cls]
                e["membrane (mV)"] = float(np.abs(mem_g - fl.state.nv)[nl].max())
                conn = go.state.l5_conn.astype(bool)
                if conn.any():
                    for key, a, b in (("ASE (nA)", fl.state.ase, r["ase"]),
                                      ("r(S) prev", fl.state.r_prev, r["r_prev"]),
                                      ("V(S) prev", fl.state.v_prev, r["v_prev"])):
                        e[key] = float(np.abs(a - b)[conn].max())
            for key in keys:
                rows[key].append(e[key])
    return {k: np.array(v) for k, v in rows.items()}


def plot_float_error(err: dict[str, np.ndarray], out: Path) -> dict[str, str]:
    plt = _plt()
    keys = [k for k in err if k != "t"]
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 1.7 * len(keys)), sharex=True)
    for ax, k in zip(axes, keys):
        v = err[k]
        ax.semilogy(err["t"], np.where(v > 0, v, np.nan), "b-", lw=0.7)
        ax.set_ylabel(k, fontsize=7)
        ok = np.isfinite(v)
        ax.set_title(f"max |golden - float| of {k}: largest {np.nanmax(v) if ok.any() else 0:.3g}"
                     f" ({ok.sum()} of {v.size} samples comparable)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("model time (s)")
    fig.suptitle("golden (fixed point) vs float reference, varied frames (model.golden_vs_float)")
    fig.tight_layout()
    fig.savefig(out / "float_error.png", dpi=110)
    plt.close(fig)
    (out / "float_error.json").write_text(json.dumps(
        {k: (float(np.nanmax(v)) if np.isfinite(v).any() else None)
         for k, v in err.items() if k != "t"}, indent=1) + "\n")
    return {"float_error.png": "largest |golden - float| of every state variable over time "
                               "(gaps: nothing comparable, i.e. the networks grew differently "
                               "or no layer-5 connection exists yet)"}


def paper_figures(out: Path, run_dir: Path | None, curves_dir: Path, duration: float,
                  seed: int) -> tuple[dict[str, str], str]:
    """Copy the reproduced figures into out/paper/; returns (files, an HTML table block)."""
    paper = out / "paper"
    paper.mkdir(parents=True, exist_ok=True)
    made = {}
    if not (curves_dir / "selectivity.json").exists():
        from model import curves
        curves.main(["--out", str(curves_dir)])
    from model.curves import FIGURES
    for name, (title, _, _, bounds) in FIGURES.items():
        src = curves_dir / f"{name}.png"
        if src.exists():
            shutil.copy(src, paper / src.name)
            made[f"paper/{src.name}"] = (f"{title}: settled y against ISI, float and golden; dashed "
                                         f"lines at the paper's boundaries {list(bounds)} ms")
    sel = json.loads((curves_dir / "selectivity.json").read_text())
    rows = "".join(
        f"<tr><td>{n}</td><td>{html.escape(PAPER_SELECTIVITY.get(n, '-'))}</td>"
        f"<td>{sel['float'].get(n)}</td><td>{sel['golden'].get(n)}</td></tr>"
        for n in sel["golden"])
    block = ("<h3>Layer-1 selectivity (ISI range in ms where the neuron is its cluster's active "
             "one)</h3><table border=1 cellpadding=3><tr><th>neuron</th><th>paper</th>"
             f"<th>float</th><th>golden</th></tr>{rows}</table>")

    if run_dir is None:
        from sim.loop import run_experiment
        from sim.output.files import write_run
        r = run_experiment("exp1", "rtl", duration_s=duration, seed=seed)
        run_dir = write_run(r, out / "runs")
    s = json.loads((run_dir / "summary.json").read_text())
    for fname, line in (("proximity.png", "distance to the followed wall over time (Fig. 22)"),
                        ("path.png", "the robot's path in the arena (Fig. 19)"),
                        ("learned_ase.png", "learned layer-4 -> layer-5 ASE per neuron (Fig. 20)"),
                        ("ase_epochs.png", "ASE of one neuron over its learning epochs (Fig. 21)"),
                        ("network.png", "the self-organised network (Fig. 23)")):
        if (run_dir / fname).exists():
            shutil.copy(run_dir / fname, paper / f"exp1_{fname}")
            made[f"paper/exp1_{fname}"] = f"{s['backend']} run of exp1: {line}"
    from sim.research.experiments import _l4
    c = s["layer_counts"]
    moves: dict[str, int] = {}
    for e in s["learned"]:
        if e["complete"] and e["cluster"] == s["follow"]:
            moves[e["move"]] = moves.get(e["move"], 0) + 1
    p = PAPER["exp1"]
    table = [("layer-2 neurons (left + right)", f"{c['l2_left']} + {c['l2_right']}", p["l2"]),
             ("layer-3 neurons (left, right)",
              f"{c['l3_left'] + c['l3_right']} ({c['l3_left']}, {c['l3_right']})", p["l3"]),
             ("layer-4 follow-side cluster", _l4(s, s["follow"]), p["l4"]),
             ("learned movements (follow side)",
              ", ".join(f"{k} {v}" for k, v in sorted(moves.items())), PAPER_EXP1_LEARNED),
             ("in 0.8-1.2 m band, last 500 s", f"{s['in_band_fraction_last_500s']:.1%}",
              p["band"]),
             ("collisions", str(s["collisions"]), p["collisions"])]
    block += (f"<h3>exp1 ({s['model_seconds']:.0f} s, backend {s['backend']}, "
              f"{html.escape(str(run_dir))}) against the paper (Sec. V)</h3>"
              "<table border=1 cellpadding=3><tr><th></th><th>this run</th><th>paper</th></tr>"
              + "".join(f"<tr><td>{a}</td><td>{html.escape(b)}</td><td>{html.escape(q)}</td></tr>"
                        for a, b, q in table) + "</table>")
    return made, block


def write_index(out: Path, sections: list[tuple[str, dict[str, str], str]]) -> Path:
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>golden vs RTL vs float"
             "</title></head><body><h1>Comparisons (make compare)</h1>"]
    for title, files, extra in sections:
        parts.append(f"<h2>{html.escape(title)}</h2><ul>")
        parts += [f"<li><a href='{f}'>{f}</a>: {html.escape(line)}"
                  + (f"<br><img src='{f}' alt='{f}' style='max-width:100%'>"
                     if f.endswith(".png") else "") + "</li>"
                  for f, line in files.items()]
        parts.append("</ul>" + extra)
    parts.append("</body></html>")
    path = out / "index.html"
    path.write_text("\n".join(parts) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim.verification.comparison_page",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/compare"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trace-seconds", type=float, default=40.0,
                    help="model seconds of the golden/RTL trace run (default 40)")
    ap.add_argument("--float-seconds", type=float, default=200.0,
                    help="model seconds of the golden/float comparison (default 200)")
    ap.add_argument("--run-dir", type=Path, default=None,
                    help="a 1500 s exp1 run directory (default out/cosim/exp1-rtl, else run one)")
    ap.add_argument("--curves", type=Path, default=Path("out/curves"))
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    run_dir = args.run_dir
    if run_dir is None:
        for cand in (Path("out/cosim/exp1-rtl"), Path("out/sim/exp1-rtl")):
            if (cand / "summary.json").exists() and json.loads(
                    (cand / "summary.json").read_text())["model_seconds"] >= 1500:
                run_dir = cand
                break
    tr = traces(args.trace_seconds, args.seed)
    made_tr = plot_traces(tr, out)
    diff = json.loads((out / "trace_differences.json").read_text())
    err = float_error(args.float_seconds, args.seed)
    made_fl = plot_membranes_and_terminals(tr, out, "float") | plot_float_error(err, out)
    made_paper, block = paper_figures(out, run_dir, args.curves, 1500.0, args.seed)
    ticks = len(tr.rows["golden"]["spk"])
    path = write_index(out, [
        (f"Golden vs RTL, {ticks} ticks of exp1, every tick", made_tr,
         f"<p>largest |RTL - golden| over the run: {html.escape(json.dumps(diff))}</p>"),
        (f"Golden (fixed point) vs float reference: the traces on the same {ticks} ticks' "
         f"frames, the largest error on {args.float_seconds:g} s of varied frames", made_fl, ""),
        ("The paper's figures, reproduced", made_paper, block)])
    print(f"wrote {path}: golden vs RTL over {ticks} ticks, largest differences {diff}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
