"""The controller's state arrays, declared once: name, shape, number kind and initial value.

Every array lives in one of three flat buffers by its kind: ``num`` (the model's number: int64
in the golden model, float64 in the float reference), ``int`` (indices, flags, counters: int64
in both) and ``log`` (the TD update log, float64). `State` is a namedtuple of views into them,
so Python reads and writes the arrays by name while the compiled kernel is handed three arrays
(`kernel_entry_source` rebuilds the views inside it: handing numba a tuple of 32 arrays costs
more per call than a tick does)."""

from __future__ import annotations

from collections import namedtuple
from math import prod
from typing import NamedTuple

import numpy as np

from . import topology as T
from .blocks.selforg import movement_orders

__all__ = ["Field", "FIELDS", "State", "Buffers", "allocate", "LOG_CAPACITY", "N_LOG_FIELDS"]

LOG_CAPACITY = 8192
N_LOG_FIELDS = 7   # tick, l4 index, movement, epoch, ase (raw), r (raw), delta (raw)
NUM, INT, LOG = "num", "int", "log"


class Field(NamedTuple):
    name: str
    shape: tuple
    kind: str          # NUM, INT or LOG


FIELDS = (
    Field("rec_phase", (5,), NUM),                 # receptor phase accumulators
    Field("tx", (T.N_TERMINALS,), NUM),            # synapse terminals x, y, U1 (4)-(7)
    Field("ty", (T.N_TERMINALS,), NUM),
    Field("tu", (T.N_TERMINALS,), NUM),
    Field("t_live", (T.N_TERMINALS,), INT),
    Field("t_src", (T.N_TERMINALS,), INT),         # static wiring (model.topology)
    Field("t_cls", (T.N_TERMINALS,), INT),
    Field("nv", (T.N_NEURONS,), NUM),              # membranes (1)-(3)
    Field("nref", (T.N_NEURONS,), INT),            # refractory ticks left
    Field("n_live", (T.N_NEURONS,), INT),
    Field("n_in", (T.N_NEURONS, 2), INT),          # input terminals (grown)
    Field("n_cls", (T.N_NEURONS,), INT),
    Field("spk_out", (T.N_NEURONS,), INT),         # last tick's gated output spikes
    Field("act", (T.N_NEURONS,), INT),             # activity traces
    Field("active", (T.N_CLUSTERS,), INT),         # active neuron per cluster, -1 none
    Field("map2", (2, T.N_L2), INT),               # self-organisation: pair -> layer-2 index
    Field("cnt2", (2,), INT),
    Field("map3", (2, T.N_L3), INT),               # (orientation, L2) -> layer-3 index
    Field("cnt3", (2,), INT),
    Field("l5_conn", (T.N_L4,), INT),              # layer 4 -> 5 connected
    Field("complete", (T.N_L4,), INT),             # learning complete
    Field("order", (T.N_L4,), INT),                # movement order (learning.PERMUTATIONS)
    Field("ase", (T.N_L4, 3), NUM),                # layer 4 -> 5 efficacy (11)
    Field("epoch", (T.N_L4, 3), INT),              # TD updates done per movement
    Field("cut", (T.N_L4, 3), INT),
    Field("r_prev", (T.N_L4, 3), NUM),             # r and V of the previous epoch (10), (14)
    Field("v_prev", (T.N_L4, 3), NUM),
    Field("ep", (9,), INT),                        # learning episode (model.blocks.learning)
    Field("motor", (3,), INT),                     # latched movement, window, gathered spikes
    Field("clock", (1,), INT),                     # ticks since reset
    Field("log", (LOG_CAPACITY, N_LOG_FIELDS), LOG),
    Field("log_n", (1,), INT),
)
State = namedtuple("State", [f.name for f in FIELDS])


class Buffers(NamedTuple):
    """The three flat buffers every `State` view lies in."""
    nums: np.ndarray
    ints: np.ndarray
    log: np.ndarray


def _offsets() -> dict[str, tuple[int, int]]:
    at = {NUM: 0, INT: 0, LOG: 0}
    out = {}
    for f in FIELDS:
        size = prod(f.shape)
        out[f.name] = (at[f.kind], at[f.kind] + size)
        at[f.kind] += size
    return out


OFFSETS = _offsets()
_SIZES = {kind: max((OFFSETS[f.name][1] for f in FIELDS if f.kind == kind), default=0)
          for kind in (NUM, INT, LOG)}


def views(buffers: Buffers) -> State:
    """The named views into ``buffers``."""
    source = {NUM: buffers.nums, INT: buffers.ints, LOG: buffers.log}
    return State(*(source[f.kind][slice(*OFFSETS[f.name])].reshape(f.shape) for f in FIELDS))


def allocate(num, one, seed: int) -> tuple[State, Buffers]:
    """The state after reset, ``num`` the model's number type and ``one`` its 1.0; the
    movement orders drawn from ``seed``."""
    buffers = Buffers(np.zeros(_SIZES[NUM], num), np.zeros(_SIZES[INT], np.int64),
                      np.zeros(_SIZES[LOG], np.float64))
    S = views(buffers)
    tables = T.static_tables()
    S.n_live[:T.L2_BASE[0]] = 1      # layer 1 and the decision neurons exist from the start
    S.n_live[T.L5_BASE:] = 1
    S.t_live[:T.T_L3_L2] = 1
    S.t_live[T.T_GATE:T.T_GATE + 2] = 1
    for name in ("t_src", "t_cls", "n_in", "n_cls"):
        getattr(S, name)[...] = tables[name]
    S.tx[:] = one
    S.active[:] = -1
    S.map2[...] = -1
    S.map3[...] = -1
    S.order[:] = movement_orders(seed, T.N_L4)
    return S, buffers


def kernel_entry_source(constants_class: str, constants) -> str:
    """Python source of ``entry(nums, ints, log, H, const_ints, const_nums, K, frame, n_ticks,
    moves_out, actives_out)``: the `State` views and the constants namedtuple rebuilt from flat
    arrays (`flatten_constants`), then ``run`` (the kernel, a global bound by the caller)."""
    kinds = {NUM: "nums", INT: "ints", LOG: "log"}
    parts = []
    for f in FIELDS:
        lo, hi = OFFSETS[f.name]
        view = f"{kinds[f.kind]}[{lo}:{hi}]"
        parts.append(view if len(f.shape) == 1 else f"{view}.reshape({f.shape!r})")
    counter = {"i": 0, "n": 0}

    def expr(value) -> str:
        if isinstance(value, tuple):
            return "(" + "".join(expr(v) + ", " for v in value) + ")"
        kind = _constant_kind(value)
        counter[kind] += 1
        return f"const_{'ints' if kind == 'i' else 'nums'}[{counter[kind] - 1}]"

    consts = ", ".join(expr(v) for v in constants)
    return ("from model.state import State\n"
            f"from model.controller import {constants_class}\n\n\n"
            "def entry(nums, ints, log, H, const_ints, const_nums, K, frame, n_ticks, moves_out,\n"
            "          actives_out):\n"
            "    S = State(\n        " + ",\n        ".join(parts) + ")\n"
            f"    C = {constants_class}({consts})\n"
            "    run(S, H, C, K, frame, n_ticks, moves_out, actives_out)  # noqa: F821\n")


def _constant_kind(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"a kernel constant must be a number, not the bool {value!r}")
    if isinstance(value, (int, np.integer)):
        return "i"
    if isinstance(value, (float, np.floating)):
        return "n"
    raise TypeError(f"a kernel constant must be a number or a tuple of them, not {value!r}")


def flatten_constants(constants) -> tuple[np.ndarray, np.ndarray]:
    """The integer and the float values of a constants namedtuple, in field order, depth first
    (the order `kernel_entry_source` reads them in)."""
    ints, nums = [], []

    def walk(value):
        if isinstance(value, tuple):
            for v in value:
                walk(v)
        elif _constant_kind(value) == "i":
            ints.append(int(value))
        else:
            nums.append(float(value))

    walk(tuple(constants))
    return np.array(ints, np.int64), np.array(nums, np.float64)
