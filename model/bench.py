"""`make bench-model`: ticks per second of the fully grown network, float and golden, one core."""

from __future__ import annotations

import time

from .controller import make_controller
from .frame import SensorFrame
from .grown import grow_fully

TICKS = 200_000


def measure(backend: str, ticks: int = TICKS) -> float:
    ctrl = grow_fully(make_controller(backend, seed=0))
    frame = SensorFrame(d_left=1.0, d_front=0.85, d_right=1.6, closest_sonar=7, follow="right")
    ctrl.run(frame, 10)          # compile
    t0 = time.perf_counter()
    ctrl.run(frame, ticks)
    return ticks / (time.perf_counter() - t0)


def main() -> None:
    live = grow_fully(make_controller("golden"))
    print(f"fully grown network: {int(live.state.n_live.sum())} neurons, "
          f"{int(live.state.t_live.sum())} synapse terminals")
    for backend in ("float", "golden"):
        rate = measure(backend)
        print(f"{backend:7s} {rate:10.0f} ticks/s  ({rate / 1000:.1f}x real time at 1 ms ticks)")


if __name__ == "__main__":
    main()
