"""How long each layer takes to name a new situation: ``python -m sim.research.step_response``.

A fresh golden model gets constant sensor frames, open loop: the front clear, the closest sonar
on the follow side, the follow-side distance held at one value after another. The first holds
grow the network (every side class with the front clear); then each step from one class's
distance to another's is measured. For layers 1-4 of the follow side (named as
``sim.perceived.PerceivedSituations`` names them) a step's latency is the time from the step
until the layer's active neuron names the new situation and keeps naming it to the end of the
hold; at layer 1 also how often the old and the new class's neurons fire during the hold (a
facilitating synapse remembers the old ISI, Sec. III-A, and a neuron just outside its range fires
on every other receptor spike). A second table counts the layer-1 side neurons' spikes at
constant distances (``steady_spikes``). A third (``ramp_crossings``) moves the side distance at
a constant rate, as a robot drifting from the wall moves it, and gives the distances at which each
layer first names the next class and from which it keeps naming it: the class boundaries as the
loop meets them.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from model import topology as T
from model.controller import make_controller
from model.frame import SensorFrame, Side
from model.params import DEFAULT, ControllerParams
from sim.perceived import PerceivedSituations

__all__ = ["Step", "Crossing", "step_responses", "steady_spikes", "ramp_crossings", "main"]

# CHOICE: one distance per side class of layer 1 (near < 0.95 m <= target <= 1.15 m < far), away
# from the class boundaries; the front at the 2-m clamp (E); the sonar beside the follow side
# (orientation J)
SIDE_M = {"near": 0.6, "target": 1.0, "far": 1.4}
FRONT_M = 2.0
_SIDE_SONAR = {Side.LEFT: 0, Side.RIGHT: 7}
GROW = ("target", "far", "target", "near", "target")
STEPS = ("target", "far", "target", "near", "target", "far", "near", "far")


@dataclass(frozen=True)
class Step:
    """One measured step: from one side class to another, the latency (ms) of layers 1-4 (None:
    not settled within the hold) and the spikes of the old and the new class's layer-1 neuron
    during the hold."""
    before: str
    after: str
    latency_ms: tuple[int | None, ...]
    old_spikes: int
    new_spikes: int


def _frame(d: float, follow: Side) -> SensorFrame:
    """The front clear, the sonar beside the follow side, that side at ``d`` m, the other clear."""
    d_left, d_right = (d, 2.0) if follow == Side.LEFT else (2.0, d)
    return SensorFrame(d_left=d_left, d_front=FRONT_M, d_right=d_right,
                       closest_sonar=_SIDE_SONAR[follow], follow=follow)


def _settled(named: list, want: str) -> int | None:
    """First tick from which every tick names ``want`` (None: the last one does not)."""
    wrong = np.flatnonzero([n != want for n in named])
    if len(wrong) == 0:
        return 0
    return None if wrong[-1] == len(named) - 1 else int(wrong[-1]) + 1


def step_responses(*, follow: Side = Side.RIGHT, hold_s: float = 8.0, grow_s: float = 15.0,
                   seed: int = 0, params: ControllerParams = DEFAULT) -> list[Step]:
    """Grow a fresh golden model on ``GROW`` (``grow_s`` each), then measure each change of
    ``STEPS``, every class held ``hold_s`` model seconds."""
    follow = Side.parse(follow)
    for name, value in (("hold_s", hold_s), ("grow_s", grow_s)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 1.0:
            raise ValueError(f"{name} must be at least 1 s, not {value!r}")
    golden = make_controller("golden", seed=seed, params=params)
    seen = PerceivedSituations(golden)
    for side_class in GROW:
        golden.run(_frame(SIDE_M[side_class], follow), int(grow_s * 1000))
    side_neurons = T.SIDE_NEURONS[int(follow)]
    letters = T.SIDE_LETTERS[int(follow)]
    classes = tuple(SIDE_M)
    hold = int(hold_s * 1000)
    steps = []
    for before, after in zip(STEPS, STEPS[1:]):
        frame = _frame(SIDE_M[after], follow)
        old, new = side_neurons[classes.index(before)], side_neurons[classes.index(after)]
        want_l1 = T.ORIENT_LETTERS[1] + T.FRONT_LETTERS[1] + letters[classes.index(after)]
        named = {layer: [] for layer in range(1, 5)}
        spikes = np.zeros(2, np.int64)
        for _ in range(hold):
            golden.run(frame, 1)
            spikes += golden.state.spk_out[[old, new]]
            for layer in named:
                named[layer].append(seen.of_layer(layer, follow))
        latency = tuple(_settled(named[layer], want_l1[1:] if layer == 2 else want_l1)
                        for layer in range(1, 5))
        steps.append(Step(before, after, latency, int(spikes[0]), int(spikes[1])))
    return steps


def steady_spikes(distances_m=(0.6, 1.0, 1.4), *, follow: Side = Side.RIGHT, settle_s: float = 30.0,
                  count_s: float = 10.0, seed: int = 0, params: ControllerParams = DEFAULT
                  ) -> dict[float, tuple[int, int, int]]:
    """Spikes of the follow side's near, target and far layer-1 neurons in ``count_s`` model
    seconds, after ``settle_s`` at each constant side distance (a fresh golden model each)."""
    follow = Side.parse(follow)
    neurons = list(T.SIDE_NEURONS[int(follow)])
    out = {}
    for d in distances_m:
        frame = _frame(d, follow)
        golden = make_controller("golden", seed=seed, params=params)
        golden.run(frame, int(settle_s * 1000))
        spikes = np.zeros(3, np.int64)
        for _ in range(int(count_s * 1000)):
            golden.run(frame, 1)
            spikes += golden.state.spk_out[neurons]
        out[d] = tuple(int(n) for n in spikes)
    return out


# CHOICE: ramps across each boundary of the side classes, each from a distance well inside one
# class (held first, so that layer 1 names it) to one well inside the next: up through the far
# boundary, down through it, down through the near one, up through it
RAMPS = ((1.0, 1.45, "far"), (1.45, 1.0, "target"), (1.0, 0.6, "near"), (0.6, 1.0, "target"))
RAMP_RATES_M_S = (0.005, 0.01, 0.02)


@dataclass(frozen=True)
class Crossing:
    """One ramp of `RAMPS`: for layers 1-4 of the follow side, the distance (m) at which the
    layer first names the ramp's class, and the distance from which it names it to the ramp's
    end (None: not before the end)."""
    first_m: tuple[float | None, ...]
    settled_m: tuple[float | None, ...]


def ramp_crossings(rate_m_s: float, *, follow: Side = Side.RIGHT, grow_s: float = 15.0,
                   hold_s: float = 8.0, seed: int = 0,
                   params: ControllerParams = DEFAULT) -> list[Crossing]:
    """For each ramp of `RAMPS` in turn (one golden model, grown on ``GROW``): its start held
    ``hold_s``, then the side distance moved to its end at ``rate_m_s`` in 10-ms steps; where
    each layer's active neuron of the follow side names the ramp's class (`Crossing`)."""
    follow = Side.parse(follow)
    if isinstance(rate_m_s, bool) or not isinstance(rate_m_s, (int, float)) or not rate_m_s > 0:
        raise ValueError(f"rate_m_s must be positive, not {rate_m_s!r}")
    golden = make_controller("golden", seed=seed, params=params)
    seen = PerceivedSituations(golden)
    for side_class in GROW:
        golden.run(_frame(SIDE_M[side_class], follow), int(grow_s * 1000))
    letters = T.SIDE_LETTERS[int(follow)]
    crossings = []
    for start, end, want in RAMPS:
        golden.run(_frame(start, follow), int(hold_s * 1000))
        letter = letters[tuple(SIDE_M).index(want)]
        distances = np.linspace(start, end, max(2, round(abs(end - start) / rate_m_s * 100)))
        named = np.zeros((4, distances.size), bool)
        for i, d in enumerate(distances):
            golden.run(_frame(float(d), follow), 10)
            for layer in range(1, 5):
                situation = seen.of_layer(layer, follow)
                named[layer - 1, i] = situation is not None and situation[-1] == letter
        at = lambda i: round(float(distances[i]), 3)  # noqa: E731
        first = tuple(at(np.argmax(row)) if row.any() else None for row in named)
        settled = tuple(None if (i := _settled(row.tolist(), True)) is None else at(i)
                        for row in named)
        crossings.append(Crossing(first, settled))
    return crossings


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.research.step_response",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--follow", default="right", help="left or right (default right)")
    p.add_argument("--hold", type=float, default=8.0, help="model s per class (default 8)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    try:
        steps = step_responses(follow=Side.parse(args.follow), hold_s=args.hold, seed=args.seed)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    fmt = lambda ms: "-" if ms is None else f"{ms}"  # noqa: E731
    print(f"side distances {SIDE_M} m, front {FRONT_M} m; ms from the step until the layer "
          f"names the new situation to the end of the {args.hold:g}-s hold (-: it does not)")
    print(f"{'step':16s} {'L1':>6s} {'L2':>6s} {'L3':>6s} {'L4':>6s}   L1 spikes: old / new neuron")
    for s in steps:
        print(f"{s.before + ' -> ' + s.after:16s} "
              + " ".join(f"{fmt(ms):>6s}" for ms in s.latency_ms)
              + f"   {s.old_spikes:>4d} / {s.new_spikes}")
    print("\nlayer-1 side neurons' spikes in 10 s, after 30 s at a constant distance")
    print(f"{'distance':>8s} {'near':>6s} {'target':>6s} {'far':>6s}")
    for d, counts in steady_spikes(follow=Side.parse(args.follow), seed=args.seed).items():
        print(f"{d:>6.2f} m " + " ".join(f"{n:>6d}" for n in counts))
    print("\nside distance (m) at which each layer's active side neuron first names the next class,"
          " and from which it names it to the ramp's end, the distance moving at a constant rate")
    print(f"{'rate':>9s} {'ramp':>18s} " + " ".join(f"{f'L{k} first/settled':>17s}" for k in
                                                    range(1, 5)))
    for rate in RAMP_RATES_M_S:
        found = ramp_crossings(rate, follow=Side.parse(args.follow), seed=args.seed)
        for (a, b, w), c in zip(RAMPS, found):
            print(f"{rate * 100:>4g} cm/s {f'{a:g}->{b:g} m {w}':>18s} "
                  + " ".join(f"{f'{fmt(f)} / {fmt(t)}':>17s}"
                             for f, t in zip(c.first_m, c.settled_m)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
