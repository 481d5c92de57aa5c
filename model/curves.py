"""`make curves`: ISI sweeps of every synapse class in both models (Figs. 3, 5, 8, 10, 12, 14)
and the selectivity of every layer-1 and decision neuron, written to out/curves/.

selectivity.json: {"float": {"A": [lo_ms, hi_ms], ...}, "golden": {...}}: the ISI range
(inclusive, swept at 1 ms) over which that neuron is the active one of its cluster when driven
by its receptor, i.e. has strictly the most output spikes; null where it never is."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tqdm import tqdm

from .params import DEFAULT
from .sweep import Bench

ISI_RANGE = range(160, 321)

# cluster: neuron -> synapse class (Sec. III-A, III-D)
CLUSTERS = {
    "front": {"D": "front_near", "E": "front_far"},
    "left": {"A": "side_near", "B": "side_mid", "C": "side_far"},
    "right": {"F": "side_near", "G": "side_mid", "H": "side_far"},
    "orient": {"I": "side_near", "J": "side_mid", "K": "side_far"},
    "decision": {"L": "decision_left", "M": "decision_right"},
}

# figure: (title, classes, ISI span, the paper's boundaries)
FIGURES = {
    "fig03_front": ("Fig. 3: layer-1 front synapses (D, E)", ("front_near", "front_far"),
                    (160, 200), (178,)),
    "fig05_side": ("Fig. 5: layer-1 side and orientation synapses",
                   ("side_near", "side_mid", "side_far"), (160, 200), (178, 182)),
    "fig08_layer2": ("Fig. 8: layer-2 synapses", ("layer2",), (160, 320), (200,)),
    "fig10_layer3": ("Fig. 10: layer-3 synapses", ("layer3",), (160, 320), (200,)),
    "fig12_decision": ("Fig. 12: decision synapses (L, M)", ("decision_left", "decision_right"),
                       (160, 200), (160, 200)),
    "fig14_layer4": ("Fig. 14: layer-4 synapses", ("layer4",), (160, 320), (200,)),
}



def selectivity(responses: dict[str, list]) -> dict[str, list | None]:
    """For each neuron, [lo, hi] of the ISIs at which it strictly out-fires its cluster."""
    out = {}
    isis = list(ISI_RANGE)
    for members in CLUSTERS.values():
        names = list(members)
        wins = {n: [] for n in names}
        for i, isi in enumerate(isis):
            counts = [responses[members[n]][i].spikes for n in names]
            best = max(counts)
            if best > 0 and counts.count(best) == 1:
                wins[names[counts.index(best)]].append(isi)
        for n in names:
            w = wins[n]
            if not w:
                out[n] = None
            elif w != list(range(w[0], w[-1] + 1)):
                raise RuntimeError(f"neuron {n} is active over a broken ISI range: {w}")
            else:
                out[n] = [w[0], w[-1]]
    return out


def plot(results: dict[str, dict[str, list]], out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    isis = list(ISI_RANGE)
    for name, (title, classes, (lo, hi), bounds) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        for c in classes:
            for backend, style in (("float", "-"), ("golden", ":")):
                ys = [r.y_max for isi, r in zip(isis, results[backend][c]) if lo <= isi <= hi]
                ax.plot(range(lo, hi + 1), ys, style, label=f"{c} ({backend})")
        for b in bounds:
            ax.axvline(b, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("ISI (ms)")
        ax.set_ylabel("settled maximum y")
        ax.set_title(title)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=120)
        plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/curves"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    classes = sorted({c for m in CLUSTERS.values() for c in m.values()}
                     | {c for f in FIGURES.values() for c in f[1]})
    results, table = {}, {}
    for backend in ("float", "golden"):
        bench = Bench(backend, DEFAULT)
        results[backend] = {c: [bench.response(c, isi) for isi in ISI_RANGE]
                            for c in tqdm(classes, desc=f"{backend} sweep")}
        table[backend] = selectivity(results[backend])
    (args.out / "selectivity.json").write_text(json.dumps(table, indent=1))
    plot(results, args.out)
    for backend, sel in table.items():
        print(backend, " ".join(f"{n}:{v}" for n, v in sel.items()))
    print(f"wrote {args.out}/selectivity.json and {len(FIGURES)} plots")


if __name__ == "__main__":
    main()
