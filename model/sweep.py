"""One synapse class and its neuron driven by a periodic receptor: the paper's ISI sweeps.

`drive(backend, class, isi_ms)` runs the receptor -> synapse terminal -> LIF neuron chain of
either model (the very step functions the controllers use) and returns the settled maximum of
y (the paper's Figs. 3, 5, 8, 10, 12, 14) and the neuron's output spike count over the last `count_ms`
and the number of input spikes that could have caused them (what decides which neuron of a cluster is active)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from . import golden, reference
from .controller import FloatController, GoldenController
from .fixed import ONE
from .params import ControllerParams, DEFAULT, SYNAPSE_CLASS_NAMES

SETTLE_MS = 40_000   # tau_facil up to 4 s: the peak y settles to ~1e-7 within 40 s
COUNT_MS = 10_000
LAG_MS = 20          # an input spike's output spike follows within a few ms


def _make_drive(arith):
    syn_step = arith.synapse_step
    mem_step = arith.membrane_step
    in_y = arith.input_from_y

    @njit
    def drive(K, C, c, period, step, one, settle, count):
        x, y, u = one, 0 * one, 0 * one
        v = 0 * one
        nref = np.zeros(1, np.int64)
        phase = 0
        ymax = 0 * one
        spikes = 0
        inputs = 0
        for t in range(settle + count):
            phase += step
            sp = 0
            if phase >= period:
                sp = 1
                phase -= period
            I = in_y(y, c, K, C)          # the membrane sees the state at the start of the tick
            v, fired = mem_step(v, nref, 0, I, c, K, C)
            x, y, u = syn_step(x, y, u, sp, c, K)
            if t >= settle:
                spikes += fired
                if y > ymax:
                    ymax = y
            if settle - LAG_MS <= t < settle + count - LAG_MS:
                inputs += sp      # inputs shifted by the neuron's latency
        return ymax, spikes, inputs
    return drive


_DRIVE = {"float": _make_drive(reference.ARITH), "golden": _make_drive(golden.ARITH)}


@dataclass(frozen=True)
class Response:
    y_max: float      # settled maximum fraction of active transmitter
    spikes: int       # output spikes in the counting window
    inputs: int       # input spikes in the counting window


class Bench:
    """Single-neuron harness for one model and one parameter set."""

    def __init__(self, backend: str, params: ControllerParams = DEFAULT):
        if backend not in _DRIVE:
            raise ValueError(f"unknown backend {backend!r}; known: {sorted(_DRIVE)}")
        self.backend = backend
        ctrl = (GoldenController if backend == "golden" else FloatController)(params=params)
        self._K, self._C = ctrl.class_table, ctrl.consts
        self._drive = _DRIVE[backend]
        if backend == "golden":
            self._units = params.receptors.phase_units_per_ms
            self._one, self._scale = np.int64(ONE), 1.0 / ONE
        else:
            self._units, self._one, self._scale = 1, 1.0, 1.0

    def response(self, cls: str, isi_ms: int, *, settle_ms: int = SETTLE_MS,
                 count_ms: int = COUNT_MS) -> Response:
        c = SYNAPSE_CLASS_NAMES.index(cls)
        step = self._units
        period = isi_ms * self._units
        if self.backend == "float":
            step, period = 1.0, float(isi_ms)
        ymax, spikes, inputs = self._drive(self._K, self._C, c, period, step, self._one,
                                           settle_ms, count_ms)
        return Response(float(ymax) * self._scale, int(spikes), int(inputs))
