"""How faithfully each layer reports the situation: ``python -m sim.research.perception``.

The golden model drives the robot in the loop; every physics step after a warm-up, the
situation named by the follow side's active layer-2, -3 and -4 neurons is compared with the one
of the active layer-1 neurons (orientation I/J/K, front D/E, side A-C or F-H). A layer-2 neuron
stands for the front/side pair that grew it, a layer-3 neuron for an orientation and a layer-2
neuron, and layer-4 neuron i is fed by layer-3 neuron i (`Controller.stats()["network"]`). The
learned movements act on the layer-4 winner, so its agreement bounds how well any learned
policy can follow the situation (docs/learning.md).

With ``--frames-of BACKEND`` another backend drives the robot instead (e.g. ``oracle``, the
wanted policy) and its frames are then replayed into a fresh golden model, open loop: the same
network rules measured on another trajectory. Also counted: how often the layer-1 situation
changes (per minute of counted time).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter

from model.controller import make_controller
from model.frame import Move, SensorFrame
from model.params import DEFAULT, ControllerParams
from sim.loop import controller_for, run_experiment
from sim.perceived import PerceivedSituations
from sim.world.laser import FRONT_OF_BODY_M, FRONT_OFFSET_M, Laser
from sim.world.sensors import Sensors

__all__ = ["PerceptionProbe", "FrameRecorder", "replay", "main"]

_KEYS = ("l2", "l3", "l4", "l4_vs_l3")


class PerceptionProbe:
    """A loop controller: the golden model, and the agreement counts of the module docstring.

    Parameters (keyword-only): ``seed``, ``params`` (of the golden model), ``warmup_s`` (model
    seconds before counting starts, while the network grows)."""
    backend = "golden"

    def __init__(self, *, seed: int = 0, params: ControllerParams = DEFAULT,
                 warmup_s: float = 300.0):
        if isinstance(warmup_s, bool) or not isinstance(warmup_s, (int, float)) or warmup_s < 0:
            raise ValueError(f"warmup_s must be a non-negative number of seconds, not {warmup_s!r}")
        self.golden = make_controller("golden", seed=seed, params=params)
        self.seen = PerceivedSituations(self.golden)
        self.warmup_ticks = int(round(warmup_s * 1000))
        self.counts: Counter = Counter()
        self._last_l1: str | None = None

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        move = self.golden.run(frame, n_ticks)
        if self.golden.ticks <= self.warmup_ticks:
            return move
        follow, seen = frame.follow, self.seen
        situation = seen.of_layer(1, follow)
        if situation is None:
            return move
        self.counts["l1_changes"] += self._last_l1 is not None and situation != self._last_l1
        self._last_l1 = situation
        w3, w4 = seen.winner(3, follow), seen.winner(4, follow)
        self.counts["steps"] += 1
        self.counts["l2"] += seen.of_layer(2, follow) == situation[1:]
        self.counts["l3"] += seen.of_layer(3, follow) == situation
        self.counts["l4"] += seen.of_layer(4, follow) == situation
        self.counts["l4_vs_l3"] += w4 == w3 and w4 >= 0
        return move

    def agreement(self) -> dict[str, float]:
        """Fraction of the counted steps on which each layer names the layer-1 situation
        (``l4_vs_l3``: the layer-4 winner is the active layer-3 neuron's partner), the number
        of counted steps and ``l1_changes``, the layer-1 situation's changes per step."""
        n = self.counts["steps"]
        return {"steps": n, **{k: (self.counts[k] / n if n else 0.0)
                               for k in _KEYS + ("l1_changes",)}}

    def stats(self) -> dict:
        return self.golden.stats()


class FrameRecorder:
    """A loop controller that drives with ``controller`` and keeps every frame it was given."""

    def __init__(self, controller):
        self.controller = controller
        self.backend = controller.backend
        self.frames: list[SensorFrame] = []

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        self.frames.append(frame)
        return self.controller.run(frame, n_ticks)

    def stats(self) -> dict:
        return self.controller.stats()


def replay(frames: list[SensorFrame], probe: PerceptionProbe, *, period_ms: int) -> PerceptionProbe:
    """Feed recorded frames to ``probe``, ``period_ms`` ticks each (open loop: its movements
    are not used)."""
    for frame in frames:
        probe.run(frame, period_ms)
    return probe


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.research.perception",
                                description=__doc__.splitlines()[0])
    p.add_argument("--arena", default="exp1")
    p.add_argument("--duration", type=float, default=900.0, help="model seconds (default 900)")
    p.add_argument("--warmup", type=float, default=300.0, help="seconds not counted (default 300)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frames-of", metavar="BACKEND",
                   help="drive with this backend and replay its frames into the golden model")
    p.add_argument("--front-offset", type=float, default=FRONT_OFFSET_M,
                   help=f"metres off the front laser region (sim.world.laser; default "
                        f"{FRONT_OFFSET_M:g}; {FRONT_OF_BODY_M:.3f}: from the front of the body)")
    args = p.parse_args(argv)
    probe = PerceptionProbe(seed=args.seed, warmup_s=args.warmup)
    sensors = Sensors(laser=Laser(front_offset_m=args.front_offset))
    driver = probe if args.frames_of is None else FrameRecorder(
        controller_for(args.frames_of, seed=args.seed))
    r = run_experiment(args.arena, driver, duration_s=args.duration, seed=args.seed,
                       sensors=sensors, progress=True)
    if driver is not probe:
        replay(driver.frames, probe, period_ms=r.period_ms)
    a = probe.agreement()
    trajectory = "its own" if driver is probe else f"{args.frames_of}'s (replayed)"
    print(f"{args.arena}, seed {args.seed}, {trajectory} trajectory, in band "
          f"{r.summary()['in_band_fraction_last_500s']:.1%} of the last 500 s; "
          f"{a['steps']} steps after {args.warmup:.0f} s: the active neuron names the layer-1 "
          "situation: " + ", ".join(f"{k} {a[k]:.1%}" for k in _KEYS)
          + f"; the layer-1 situation changes {a['l1_changes'] * 60000 / r.period_ms:.1f} "
          "times a minute")
    return 0


if __name__ == "__main__":
    sys.exit(main())
