"""The controller's state, declared once: every array with its name, shape, number kind, role,
signedness and index order; the learning episode's fields by name; the state after reset
(`initial`) and where two states differ (`diff`).

Every array lives in one of three flat buffers by its kind: ``num`` (the model's number: int64
in the golden model, float64 in the float reference), ``int`` (indices, flags, counters: int64
in both) and ``log`` (the TD update log, float64). `State` is a namedtuple of views into them,
so Python reads and writes the arrays by name while the compiled kernel is handed three arrays
(`kernel_entry_source` rebuilds the views inside it: handing numba a tuple of 32 arrays costs
more per call than a tick does).

The two RTLs keep the same arrays: the sequencer in RAM regions (`hdl.seq.layout`, the arrays
of `DYNAMIC` and `HOLD`), the lane controller in memories and registers read back through its
readback port (`readback_regions`: `DYNAMIC`, `STATIC` and `HOLD`). An array of `Field.items`
is indexed by an item (a neuron, a layer-4 neuron) and a short second axis (a neuron's two
inputs, the three movements): the sequencer keeps it item fastest (``ase[j, m]`` at
``m * N_L4 + j``), the lane controller's readback addresses it as ``j << 2 | m`` (the second
axis padded to a power of two); every other array is row-major in both. `width` gives the bits
each array's values need for the fixed-point parameters.
"""

from __future__ import annotations

from collections import namedtuple
from math import prod
from typing import Mapping, NamedTuple

import numpy as np

from . import topology as T
from .blocks.receptors import TURN_VALUE_MAX
from .blocks.selforg import movement_orders
from .fixed import ASE_BITS, F_SYN, MEM_BITS, FixedParams

__all__ = ["Field", "FIELDS", "FIELD", "State", "Buffers", "allocate", "initial", "LOG_CAPACITY",
           "N_LOG_FIELDS", "LOG_COLUMNS", "filled_log", "EP_FIELDS", "EP_RUNNING", "EP_L4",
           "EP_MOVEMENT", "EP_TICK", "EP_CHANGED", "EP_L1", "HOLD", "HOLD_BEST", "new_hold",
           "DYNAMIC", "STATIC", "RECORD", "ReadbackRegion", "readback_regions", "width",
           "Difference", "diff"]

LOG_CAPACITY = 8192
# the TD update log's columns: tick, l4 index, movement, epoch, ase (raw), r (raw), delta (raw)
LOG_COLUMNS = ("tick", "l4", "movement", "epoch", "ase", "r", "delta")
N_LOG_FIELDS = len(LOG_COLUMNS)
NUM, INT, LOG = "num", "int", "log"
# a field's role: changed by the tick, set at reset only (wiring, movement orders), or the golden
# model's own record (the TD log, which neither RTL holds as state)
TICK, WIRING, RECORDED = "tick", "wiring", "record"

# The learning episode S.ep (model.blocks.learning), by name: running, layer-4 index, movement,
# tick in the epoch, changed flag, then the active neuron of each layer-1 cluster at the start of
# the epoch. The kernel reads them by these constants (numba takes a module's ints as constants).
EP_FIELDS = ("running", "l4", "movement", "tick", "changed") + tuple(
    f"l1_{T.CLUSTERS[c][0]}" for c in T.L1_CLUSTERS)
EP_RUNNING, EP_L4, EP_MOVEMENT, EP_TICK, EP_CHANGED = (
    EP_FIELDS.index(k) for k in ("running", "l4", "movement", "tick", "changed"))
EP_L1 = EP_FIELDS.index("l1_" + T.CLUSTERS[T.L1_CLUSTERS[0]][0])    # then one per cluster


class Field(NamedTuple):
    name: str
    shape: tuple
    kind: str                 # NUM, INT or LOG
    role: str = TICK          # TICK, WIRING or RECORDED
    signed: bool = False      # takes negative values (-1: no neuron or terminal; V'; -1 regime)
    items: bool = False       # indexed by an item and a short second axis (module docstring)


N_MOVES = len(T.L5_NAMES)
FIELDS = (
    Field("rec_phase", (5,), NUM),                 # receptor phase accumulators
    Field("tx", (T.N_TERMINALS,), NUM),            # synapse terminals x, y, U1 (4)-(7)
    Field("ty", (T.N_TERMINALS,), NUM),
    Field("tu", (T.N_TERMINALS,), NUM),
    Field("t_live", (T.N_TERMINALS,), INT),
    Field("t_src", (T.N_TERMINALS,), INT, WIRING, signed=True),   # static wiring (topology)
    Field("t_cls", (T.N_TERMINALS,), INT, WIRING),
    Field("nv", (T.N_NEURONS,), NUM),              # membranes (1)-(3)
    Field("nref", (T.N_NEURONS,), INT),            # refractory ticks left
    Field("n_live", (T.N_NEURONS,), INT),
    Field("n_in", (T.N_NEURONS, 2), INT, signed=True, items=True),   # input terminals (grown)
    Field("n_cls", (T.N_NEURONS,), INT, WIRING),
    Field("spk_out", (T.N_NEURONS,), INT),         # last tick's gated output spikes
    Field("act", (T.N_NEURONS,), INT),             # activity traces
    Field("active", (T.N_CLUSTERS,), INT, signed=True),  # active neuron per cluster, -1 none
    Field("map2", (2, T.N_L2), INT, signed=True),  # self-organisation: pair -> layer-2 index
    Field("cnt2", (2,), INT),
    Field("map3", (2, T.N_L3), INT, signed=True),  # (orientation, L2) -> layer-3 index
    Field("cnt3", (2,), INT),
    Field("l5_conn", (T.N_L4,), INT),              # layer 4 -> 5 connected
    Field("complete", (T.N_L4,), INT),             # learning complete
    Field("order", (T.N_L4,), INT, WIRING),        # movement order (selforg.PERMUTATIONS)
    Field("ase", (T.N_L4, N_MOVES), NUM, items=True),     # layer 4 -> 5 efficacy (11)
    Field("epoch", (T.N_L4, N_MOVES), INT, items=True),   # TD updates done per movement
    Field("cut", (T.N_L4, N_MOVES), INT, items=True),
    Field("r_prev", (T.N_L4, N_MOVES), NUM, items=True),  # r and V of the previous epoch (10),
    Field("v_prev", (T.N_L4, N_MOVES), NUM, signed=True, items=True),   # (14)
    Field("ep", (len(EP_FIELDS),), INT, signed=True),     # learning episode (EP_FIELDS)
    Field("motor", (3,), INT),                     # latched movement, window, gathered spikes
    Field("clock", (1,), INT),                     # ticks since reset
    Field("log", (LOG_CAPACITY, N_LOG_FIELDS), LOG, RECORDED),   # LOG_COLUMNS
    Field("log_n", (1,), INT, RECORDED),
)
State = namedtuple("State", [f.name for f in FIELDS])
# the protocol variants' state H (model.blocks.learning.HOLD_*), kept out of `State`: the RTLs
# hold it beside the state (the lane controller only in a build with a variant on)
HOLD_INITIAL = (-1, -1, 0, 0, 0, 0, 0)
HOLD_PERSIST_INITIAL = (0, -1, -1, -1, -1)      # model.blocks.motor.PERSIST_*
HOLD_PROGRESS_INITIAL = (0,)                    # H[HOLD_BEST], after those (relearn_progress)
HOLD_BEST = len(HOLD_INITIAL) + len(HOLD_PERSIST_INITIAL)
HOLD = Field("hold", (len(HOLD_INITIAL),), INT, signed=True)
FIELD = {f.name: f for f in FIELDS + (HOLD,)}
DYNAMIC = tuple(f.name for f in FIELDS if f.role == TICK)        # the arrays the tick changes
STATIC = tuple(f.name for f in FIELDS if f.role == WIRING)       # set at reset only
RECORD = tuple(f.name for f in FIELDS if f.role == RECORDED)     # the TD log


def new_hold(fixed=None) -> np.ndarray:
    """State H of the protocol variants of `LearningParams` (model.blocks.learning.HOLD_*):
    the layer-4 winner of each cluster, how long it has held (saturating), the turn regime
    latched at the episode's start, how long the follow-side winner has held out of the target
    distance, (13)'s value when the movement started (turn_from_start); with
    ``fixed.persist_l1`` (`model.blocks.motor`) also whether the latched movement persists and
    the layer-1 neurons active at its latch; with ``fixed.relearn_progress_mm`` (those slots as
    well, then) the distance from the target range nearest since the time out of it began."""
    hold = HOLD_INITIAL
    if fixed is not None and (fixed.persist_l1 or fixed.relearn_progress_mm):
        hold += HOLD_PERSIST_INITIAL
    if fixed is not None and fixed.relearn_progress_mm:
        hold += HOLD_PROGRESS_INITIAL
    return np.array(hold, np.int64)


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


def allocate(num, one, seed: int, *, away_first: bool) -> tuple[State, Buffers]:
    """The state after reset, ``num`` the model's number type and ``one`` its 1.0; the
    movement orders `movement_orders(seed, away_first=away_first)`."""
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
    S.order[:] = movement_orders(seed, away_first=away_first)
    return S, buffers


def initial(num, one, seed: int, *, away_first: bool) -> State:
    """The state after reset (`allocate`) with arrays of ``num`` (int64 for the golden model,
    float64 for the float reference), ``one`` the value 1.0 in them."""
    return allocate(num, one, seed, away_first=away_first)[0]


def filled_log(state, columns=LOG_COLUMNS) -> np.ndarray:
    """The TD log's filled rows (``log_n``) in ``columns`` (names of `LOG_COLUMNS`)."""
    cols = [LOG_COLUMNS.index(c) for c in columns]
    return np.asarray(_get(state, "log"))[:int(_get(state, "log_n")[0])][:, cols]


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


def _get(state, name: str):
    return state[name] if isinstance(state, Mapping) else getattr(state, name)


class ReadbackRegion(NamedTuple):
    """One array in the lane controller's readback address space (`hdl.controller.Region`):
    ``depth`` addresses, index ``row * stride + column`` for ``columns`` columns of each row
    (an array of `Field.items`: ``item << 2 | m``; else the flat row-major index)."""
    name: str
    depth: int
    signed: bool
    stride: int
    columns: int


def readback_regions() -> tuple[ReadbackRegion, ...]:
    """The lane controller's readback map, region number = position: the arrays of `DYNAMIC` and
    `STATIC` in `FIELDS` order, then `HOLD`."""
    out = []
    for f in FIELDS + (HOLD,):
        if f.role == RECORDED:
            continue
        if f.items:
            stride = 1 << (f.shape[1] - 1).bit_length()
            out.append(ReadbackRegion(f.name, f.shape[0] * stride, f.signed, stride, f.shape[1]))
        else:
            out.append(ReadbackRegion(f.name, prod(f.shape), f.signed, 1, 1))
    return tuple(out)


def _bits(most: int) -> int:
    """Bits of an unsigned number up to ``most``."""
    return max(1, int(most).bit_length())


def width(name: str, fixed: FixedParams) -> int | None:
    """Bits that hold every value the array ``name`` takes under ``fixed`` (with the sign bit if
    `Field.signed`); the widest element for ``ep``, ``motor`` and ``hold``. None where the model
    sets no bound: the clock (each RTL counts it modulo its own width), the log, and r', V'
    (the lane controller sizes them from its TD arithmetic's ranges, `hdl.controller.td_ranges`)."""
    fx = fixed
    if not isinstance(fx, FixedParams):
        raise TypeError(f"fixed must be a FixedParams, not {fx!r}")
    neuron = _bits(T.N_NEURONS - 1) + 1            # a neuron index or -1
    period = max(fx.phase_at_zero + fx.phase_per_mm * fx.d_max_mm, *(int(v) for v in
                 fx.orient_phase), *(int(v) for v in fx.decision_phase))
    tick = max(fx.epoch_ticks, fx.turn_epoch_ticks)
    widths = {
        "rec_phase": _bits(period), "tx": F_SYN + 1, "ty": F_SYN, "tu": F_SYN,
        "t_live": 1, "t_src": neuron, "t_cls": _bits(len(fx.use) - 1),
        "nv": MEM_BITS, "nref": _bits(fx.refractory), "n_live": 1,
        "n_in": _bits(T.N_TERMINALS - 1) + 1, "n_cls": _bits(len(fx.use) - 1), "spk_out": 1,
        "act": _bits(fx.act_max), "active": neuron,
        "map2": _bits(T.N_L2 - 1) + 1, "cnt2": _bits(T.N_L2),
        "map3": _bits(T.N_L3 - 1) + 1, "cnt3": _bits(T.N_L3),
        "l5_conn": 1, "complete": 1, "order": _bits(prod(range(1, N_MOVES + 1)) - 1),
        "ase": ASE_BITS, "epoch": _bits(fx.epochs), "cut": 1,
        "ep": max(neuron, _bits(T.N_L4 - 1) + 1, _bits(tick) + 1),
        "motor": max(N_MOVES, _bits(fx.motor_window)),
        "hold": max(neuron, _bits(max(fx.start_hold_ticks, fx.relearn_ticks,
                                      TURN_VALUE_MAX)) + 1),
    }
    if name not in FIELD:
        raise ValueError(f"no state array {name!r}")
    return widths.get(name)


class Difference(NamedTuple):
    """Where one array of two states differs: the first differing indices (into the arrays as
    given) and the values there, or ``shapes`` when the shapes differ or one lacks the array."""
    name: str
    at: tuple                 # index tuples
    a: tuple
    b: tuple
    shapes: tuple = ()        # (shape in a, shape in b), None for a missing array

    def __str__(self) -> str:
        if self.shapes:
            return f"{self.name}: shapes {self.shapes[0]} and {self.shapes[1]}"
        at = ", ".join(str(i[0] if len(i) == 1 else i) for i in self.at)
        return f"{self.name} differs at {at}: {list(self.a)} against {list(self.b)}"


def diff(a, b, names=None, *, first: int = 6) -> list[Difference]:
    """Where the states ``a`` and ``b`` differ, one `Difference` per differing array of
    ``names`` (default: every array of ``b``) with its first ``first`` differing indices.
    ``a`` and ``b`` are `State`s or mappings of arrays (snapshots, RTL readbacks, `Layout.state`);
    an array missing from either, or of another shape, differs."""
    if names is None:
        names = tuple(b._fields if isinstance(b, tuple) else b)
    out = []
    for k in names:
        x = _find(a, k)
        y = _find(b, k)
        if x is None or y is None or x.shape != y.shape:
            out.append(Difference(k, (), (), (), (None if x is None else x.shape,
                                                  None if y is None else y.shape)))
        elif not np.array_equal(x, y):
            where = np.argwhere(x != y)[:first]
            at = tuple(tuple(int(i) for i in w) for w in where)
            out.append(Difference(k, at, tuple(x[i].item() for i in at),
                                  tuple(y[i].item() for i in at)))
    return out


def _find(state, name: str):
    if isinstance(state, Mapping):
        v = state.get(name)
    else:
        v = getattr(state, name, None)
    return None if v is None else np.asarray(v)
