"""Golden model against float reference on varied sensor input (`python -m model.golden_vs_float`).

Both controllers see the same frames (distances on whole millimetres, so both receptors have
identical ISIs); per tick we compare every cluster's active neuron (by what it stands for:
layer-1 index, layer-2 pair, layer-3/4 orientation and pair) and the motor command, and track
the largest difference of each state variable while the two networks have the same shape."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import numpy as np

from . import topology as T
from .controller import FloatController, GoldenController
from .fixed import F_MEM
from .frame import SensorFrame
from .params import SYNAPSE_CLASS_NAMES


def varied_frames(seconds: float, seed: int):
    """(frame, duration in ticks) segments: a random walk of distances, sonar and side."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.4, 2.0, 3)
    follow = int(rng.integers(2))
    t, out = 0, []
    while t < seconds * 1000:
        n = int(rng.integers(200, 3000))
        d = np.clip(d + rng.normal(0, 0.12, 3), 0.2, 2.3)
        if rng.random() < 0.02:
            follow ^= 1
        sonar = int(rng.integers(16)) if rng.random() < 0.3 else (7 if follow else 0)
        mm = np.round(d, 3)
        out.append((SensorFrame(*mm, sonar, follow), n))
        t += n
    return out


def _keys(ctrl, actives: np.ndarray) -> np.ndarray:
    """Replace grown-neuron indices by what they stand for (stable across models)."""
    S = ctrl.state
    keys = actives.copy()
    for side in range(2):
        inv2 = {int(i): pair for pair, i in enumerate(S.map2[side]) if i >= 0}
        inv3 = {int(i): (code // T.N_L2, inv2.get(code % T.N_L2, -9))
                for code, i in enumerate(S.map3[side]) if i >= 0}
        for c, base, table in ((T.C_L2[side], T.L2_BASE[side], inv2),
                               (T.C_L3[side], T.L3_BASE[side], inv3),
                               (T.C_L4[side], T.L4_BASE[side], inv3)):
            col = keys[:, c]
            for i in np.unique(col[col >= 0]):
                k = table.get(int(i) - base, -9)
                k = k if isinstance(k, int) else k[0] * 16 + k[1]
                col[col == i] = 1000 + k
    return keys


@dataclass
class Report:
    ticks: int = 0
    active_agree: np.ndarray = field(default_factory=lambda: np.zeros(T.N_CLUSTERS, np.int64))
    all_active_agree: int = 0
    motor_agree: int = 0
    max_err: dict = field(default_factory=dict)

    def summary(self) -> str:
        lines = [f"ticks compared: {self.ticks}",
                 f"ticks with every active neuron equal: {self.all_active_agree / self.ticks:.4%}",
                 f"ticks with equal motor command: {self.motor_agree / self.ticks:.4%}"]
        for c, (name, _, _) in enumerate(T.CLUSTERS):
            lines.append(f"  active {name:9s} equal {self.active_agree[c] / self.ticks:.4%}")
        for k, v in self.max_err.items():
            lines.append(f"  max |golden - float| {k:34s} {v:.3e}")
        return "\n".join(lines)


def compare(seconds: float = 200.0, seed: int = 0) -> Report:
    fl, go = FloatController(seed=seed), GoldenController(seed=seed)
    rep = Report()
    unit_mv = np.array([fl.params.neuron.r_in_mohm * (1.0 if c.name == "layer5" else c.ase_na)
                        for c in fl.params.synapses])
    err = {k: 0.0 for k in ("membrane (mV)", "ASE (nA)", "r(S) prev", "V(S) prev")}
    for frame, n in varied_frames(seconds, seed):
        a_f = np.zeros((n, T.N_CLUSTERS), np.int64)
        a_g = np.zeros((n, T.N_CLUSTERS), np.int64)
        m_f = fl.run_trace(frame, n, actives=a_f)
        m_g = go.run_trace(frame, n, actives=a_g)
        k_f, k_g = _keys(fl, a_f), _keys(go, a_g)
        eq = k_f == k_g
        rep.ticks += n
        rep.active_agree += eq.sum(axis=0)
        rep.all_active_agree += int(eq.all(axis=1).sum())
        rep.motor_agree += int((m_f == m_g).sum())
        same_shape = (np.array_equal(fl.state.n_live, go.state.n_live)
                      and np.array_equal(fl.state.n_in, go.state.n_in))
        if same_shape:
            r = go.real()
            live = go.state.t_live.astype(bool)
            z_f = 1 - fl.state.tx - fl.state.ty
            z_g = 1 - r["x"] - r["y"]
            for key, a, b in (("x", fl.state.tx, r["x"]), ("y", fl.state.ty, r["y"]),
                              ("z", z_f, z_g), ("U1", fl.state.tu, r["u"])):
                diff = np.abs(a - b)
                for k in np.nonzero(live)[0]:
                    name = f"synapse {key} ({SYNAPSE_CLASS_NAMES[go.state.t_cls[k]]})"
                    err[name] = max(err.get(name, 0.0), float(diff[k]))
            nl = go.state.n_live.astype(bool)
            mem_g = go.state.nv / 2.0 ** F_MEM * unit_mv[go.state.n_cls]
            err["membrane (mV)"] = max(err["membrane (mV)"], float(np.abs(mem_g - fl.state.nv)[nl].max()))
            conn = go.state.l5_conn.astype(bool)
            if conn.any():
                for key, a, b in (("ASE (nA)", fl.state.ase, r["ase"]),
                                  ("r(S) prev", fl.state.r_prev, r["r_prev"]),
                                  ("V(S) prev", fl.state.v_prev, r["v_prev"])):
                    err[key] = max(err[key], float(np.abs(a - b)[conn].max()))
    rep.max_err = err
    return rep


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=200.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print(compare(args.seconds, args.seed).summary())


if __name__ == "__main__":
    main()
