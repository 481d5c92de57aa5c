"""Calibration of the layer-1 and decision ASE values (the paper leaves them open).

A layer-1 neuron fires once per receptor spike when its synapse's settled y is high enough,
and less often below (Sec. III-A: "one presynaptic spike results in one output spike if greater
than 16.76% of neurotransmitters are utilized"). For each class this finds, by bisection on the
float model, the smallest ASE that gives one output spike per input at a given ISI, and places
the ASE in the middle of the window that makes the neuron fire at full rate exactly over the
paper's range. Run `python -m model.calibrate`; the printed values are the ones in
model/params.py.
"""

from __future__ import annotations

import math

from .params import DEFAULT
from .sweep import Bench

# class -> (ISIs that must fire at full rate, ISIs that must not): the paper's boundaries
TARGETS = {
    "front_near": ((177,), (178,)),          # D: ISI < 178 ms
    "front_far": ((178,), (177,)),           # E: ISI >= 178 ms
    "side_near": ((177,), (178,)),           # A, F, I: below 178 ms
    "side_mid": ((178, 182), (177, 183)),    # B, G, J: 178-182 ms
    "side_far": ((183,), (182,)),            # C, H, K: above 182 ms
    "decision_left": ((180,), (181,)),       # L: active at 160 ms (boundary at the midpoint)
    "decision_right": ((181,), (180,)),      # M: active at 200 ms
}


def full_rate_ase(bench_for, cls: str, isi: int, lo: float = 5.0, hi: float = 40.0) -> float:
    """Smallest ASE (nA) for which the neuron fires once per input spike at this ISI."""
    def full(ase):
        r = bench_for(ase).response(cls, isi)
        return r.spikes >= r.inputs - 1   # one output per input (window edges: +-1)
    if full(lo) or not full(hi):
        raise RuntimeError(f"{cls} at {isi} ms: full-rate ASE not within [{lo}, {hi}] nA")
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if full(mid) else (mid, hi)
    return hi


def calibrate(params=DEFAULT) -> dict[str, tuple[float, float, float]]:
    """class -> (lowest allowed ASE, highest allowed ASE, chosen ASE = geometric mid)."""
    out = {}
    for cls, (inside, outside) in TARGETS.items():
        bench_for = lambda ase, cls=cls: Bench("float", params.with_synapse(cls, ase_na=ase))  # noqa: E731
        need = max(full_rate_ase(bench_for, cls, isi) for isi in inside)
        limit = min(full_rate_ase(bench_for, cls, isi) for isi in outside)
        if not need < limit:
            raise RuntimeError(f"{cls}: no ASE fires at full rate on {inside} but not {outside}")
        out[cls] = (need, limit, math.sqrt(need * limit))
    return out


def main() -> None:
    for cls, (lo, hi, mid) in calibrate().items():
        print(f"{cls:15s} window [{lo:.6f}, {hi:.6f}) nA  width {(hi / lo - 1) * 1e6:7.1f} ppm"
              f"  -> ASE {mid:.6f} nA")


if __name__ == "__main__":
    main()
