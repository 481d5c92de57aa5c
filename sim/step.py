"""A physics step's sensing, control and safety decision in one compiled call, for the model
backends (float and golden).

The loop (`sim.loop`) does the same three things one call each for every backend: the scanner's
readings (`sim.world.scan`), ``controller.run(frame, period_ms)``, the limiter's decision
(`sim.world.limiter`). For a `model.controller.Controller` those are compiled code already, and what
remains between them is Python: building the frame, encoding it, checking arguments, converting
movements. `CompiledStep` runs the same compiled functions from one compiled function, `_step`,
and writes the step's row of the run's logs there, so a step costs the loop one call besides the
physics. The arithmetic is the same functions on the same values: a run gives the same
trajectory either way (tests/test_sim_step.py).
"""

from __future__ import annotations

import math
import types

import numpy as np

from model.controller import Controller as ModelController
from model.controller import encode_into
from model.jit import cached_njit
from sim.world.limiter import Limiter, _decide
from sim.world.scan import Scanner, _scan

__all__ = ["CompiledStep"]


def _step(k, x, y, th, row, scan, call, mm_max, follow, limit_on, limit, poses, sensed, moves,
          drives):
    """Step ``k`` from the pose (x, y, th): sense (``scan``: `_scan`'s arguments after the pose
    and the noise row), encode the frame and run the kernel (``call``: its arguments, the frame
    and the movements buffer among them), decide what to drive; logs row ``k``; returns the
    movement to drive. ``kernel`` is a global bound by `CompiledStep`."""
    d_left, d_front, d_right, closest = _scan(x, y, th, row, *scan)
    vetoed = k > 0 and moves[k - 1] != drives[k - 1]    # the last command was not driven
    encode_into(call[7], d_left, d_front, d_right, closest, follow, vetoed, mm_max)
    kernel(*call)  # noqa: F821 (bound by CompiledStep)
    move = call[9][call[8] - 1]
    driven = _decide(move, scan[-2], scan[-1], *limit) if limit_on else move
    poses[k, 0], poses[k, 1], poses[k, 2] = x, y, th
    sensed[k, 0], sensed[k, 1], sensed[k, 2], sensed[k, 3] = d_left, d_front, d_right, closest
    moves[k], drives[k] = move, driven
    return driven


_COMPILED: dict[str, object] = {}


def _compiled(backend: str, kernel):
    """`_step` with ``kernel`` bound as a global (numba takes globals as constants and caches a
    function with them, not a closure), compiled once per backend."""
    if backend not in _COMPILED:
        fn = types.FunctionType(_step.__code__, {**globals(), "kernel": kernel}, "_step")
        _COMPILED[backend] = cached_njit(f"step-{backend}")(fn)
    return _COMPILED[backend]


class CompiledStep:
    """The step of a run of ``n_steps`` with a model ``controller``, for ``period_ms`` ticks a
    step: ``step(k, pose)`` senses with ``scanner``, runs the controller, applies ``limiter``
    (None: none) and returns the movement to drive; the logs fill row by row:
    ``poses`` (x, y, heading), ``sensed`` (d_left, d_front, d_right, closest sonar), ``moves``,
    ``drives``."""

    def __init__(self, controller: ModelController, scanner: Scanner, limiter: Limiter | None, *,
                 period_ms: int, follow: int, n_steps: int, forward_speed: float,
                 turn_rate: float):
        if not isinstance(controller, ModelController):
            raise TypeError(f"controller must be a model.controller.Controller, not "
                            f"{controller!r}")
        kernel, self._call, self._mm_max = controller.kernel_call(period_ms)
        self._fn = _compiled(controller.backend, kernel)
        self._scanner = scanner
        self._follow = int(follow)
        self._limit_on = limiter is not None
        if limiter is None:    # the arguments are typed all the same; a limiter of the speeds
            limiter = Limiter(forward_speed=forward_speed, turn_rate=turn_rate)
        self._limit = limiter.compiled()
        self.poses = np.zeros((n_steps, 3))
        self.sensed = np.zeros((n_steps, 4))
        self.moves = np.zeros(n_steps, np.uint8)
        self.drives = np.zeros(n_steps, np.uint8)

    def __call__(self, k: int, pose: tuple[float, float, float]) -> int:
        x, y, th = pose
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise ValueError(f"pose must be three finite numbers, not {pose!r}")
        return self._fn(k, x, y, th, self._scanner.next_row(), self._scanner.arguments,
                        self._call, self._mm_max, self._follow, self._limit_on, self._limit,
                        self.poses, self.sensed, self.moves, self.drives)
