"""`make bench-model`: ticks per second of the fully grown network, float and golden, one core:
the best of REPEATS runs of TICKS ticks (the best is the one least disturbed by other work on
the machine), each one call of the compiled kernel."""

from __future__ import annotations

import time

from .controller import make_controller
from .frame import SensorFrame
from .grown import grow_fully

TICKS = 100_000
REPEATS = 7


def measure(backend: str, ticks: int = TICKS, repeats: int = REPEATS) -> float:
    ctrl = grow_fully(make_controller(backend, seed=0))
    frame = SensorFrame(d_left=1.0, d_front=0.85, d_right=1.6, closest_sonar=7, follow="right")
    ctrl.run(frame, 10)          # compile
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        ctrl.run(frame, ticks)
        best = max(best, ticks / (time.perf_counter() - t0))
    return best


def main() -> None:
    live = grow_fully(make_controller("golden"))
    print(f"fully grown network: {int(live.state.n_live.sum())} neurons, "
          f"{int(live.state.t_live.sum())} synapse terminals")
    for backend in ("float", "golden"):
        rate = measure(backend)
        print(f"{backend:7s} {rate:10.0f} ticks/s  ({rate / 1000:.1f}x real time at 1 ms ticks)")


if __name__ == "__main__":
    main()
