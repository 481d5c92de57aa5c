"""The controller object: float reference or golden model behind one interface.

One call per tick (`tick`), or many ticks with the same frame (`run`), sensor frame in, motor
command out; `state` gives read access to every state variable, `stats()` a summary."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from . import topology as T
from .fixed import derive, F_ASE, F_MEM, F_TD, ONE
from .frame import N_FRAME, VETOED, Move, SensorFrame
from .jit import cached_njit
from .kernel import make_kernel
from .params import ControllerParams, DEFAULT
from .state import LOG_CAPACITY, N_LOG_FIELDS, State, allocate, flatten_constants, new_hold
from .state import initial as initial_state

__all__ = ["Controller", "FloatController", "GoldenController", "make_controller", "BACKENDS",
           "situations", "State", "LOG_CAPACITY", "N_LOG_FIELDS", "golden_constants",
           "initial_state", "new_hold", "encode_into"]

_NO_RECORD = np.zeros((0, T.N_CLUSTERS), np.int64)


@cached_njit("frame")
def encode_into(frame, d_left, d_front, d_right, closest_sonar, follow, vetoed, mm_max):
    """A sensor frame encoded into ``frame`` (`N_FRAME` values) without Python: the golden model's
    `GoldenController.encode` (whole mm, rounded half to even as Python's ``round``, at most
    ``mm_max``) for ``mm_max >= 0``, the float reference's (metres as they are) for -1."""
    if mm_max >= 0:
        frame[0] = min(np.rint(d_left * 1000.0), mm_max)
        frame[1] = min(np.rint(d_front * 1000.0), mm_max)
        frame[2] = min(np.rint(d_right * 1000.0), mm_max)
    else:
        frame[0], frame[1], frame[2] = d_left, d_front, d_right
    frame[3], frame[4], frame[VETOED] = closest_sonar, follow, vetoed


def check_ticks(n_ticks) -> int:
    """A run's tick count, checked; as an int."""
    if isinstance(n_ticks, bool) or not isinstance(n_ticks, (int, np.integer)) or n_ticks < 1:
        raise ValueError(f"n_ticks must be a positive integer, not {n_ticks!r}")
    return int(n_ticks)


def check_run(frame: SensorFrame, n_ticks) -> int:
    """The arguments of every backend's ``run_trace``, checked; n_ticks as an int."""
    n_ticks = check_ticks(n_ticks)
    if not isinstance(frame, SensorFrame):
        raise TypeError(f"frame must be a SensorFrame, not {frame!r}")
    return n_ticks


def _float_constant_values(p: ControllerParams, fx) -> dict:
    cls = p.synapses
    arr = lambda vals: np.array(vals, np.float64)  # noqa: E731
    fields = dict(
        tau_rec=arr([c.tau_rec_ms for c in cls]), tau_in=arr([c.tau_in_ms for c in cls]),
        tau_facil=arr([c.tau_facil_ms or 1.0 for c in cls]),
        facil=np.array([int(c.facilitating) for c in cls], np.int64),
        use=arr([c.u_se for c in cls]), ase=arr([c.ase_na for c in cls]),
        r_in=p.neuron.r_in_mohm, ase_gate=p.synapse("decision_gate").ase_na,
        tau_mem=p.neuron.tau_mem_ms, threshold=p.neuron.threshold_mv, reset=p.neuron.reset_mv,
        refractory=p.neuron.refractory_ms,
        isi_at_zero=p.receptors.isi_at_zero_ms, isi_per_m=p.receptors.isi_per_m,
        orient_isi=arr(p.receptors.orient_isi_ms), decision_isi=arr(p.receptors.decision_isi_ms),
        turn_near=p.learning.turn_near_m, turn_far=p.learning.turn_far_m,
        phase_step=1.0, phase_eps=1e-9,   # ms per tick; the accumulator's float rounding
        front_far_m=p.learning.front_far_m, forward_offset=p.learning.forward_offset,
        v0=p.learning.v0, v_coef=arr(p.learning.v_coef), gamma=p.learning.gamma,
        eta=p.learning.eta_na, ase_init=p.learning.ase_init_na, ase_max=p.learning.ase_max_na,
        turn_small_difference=p.learning.turn_small_difference_na,
        forward_stop=p.learning.forward_stop_m,
        relearn_progress=p.learning.relearn_progress_m, progress_scale=1000.0,   # H[HOLD_BEST]: mm
    )
    fields.update(_shared_constants(fx))
    return _values_only(fields)


def _shared_constants(fx) -> dict:
    """Constants of the shared discrete blocks: identical in both models."""
    return dict(act_shift=fx.act_shift, act_inc=fx.act_inc, act_max=fx.act_max,
                act_hysteresis=fx.act_hysteresis,
                motor_window=fx.motor_window, epoch_ticks=fx.epoch_ticks, epochs=fx.epochs,
                turn_ideal_toward=fx.turn_ideal_toward, turn_ideal_away=fx.turn_ideal_away,
                winner_interrupt=fx.winner_interrupt,
                start_hold_ticks=fx.start_hold_ticks, turn_epoch_ticks=fx.turn_epoch_ticks,
                regime_from_start=fx.regime_from_start,
                regime_from_layer1=fx.regime_from_layer1, relearn_ticks=fx.relearn_ticks,
                turn_from_start=fx.turn_from_start, persist_l1=fx.persist_l1,
                stop_l1=fx.stop_l1)


def _golden_constant_values(fx) -> dict:
    fields = {k: getattr(fx, k) for k in fx.__dataclass_fields__}
    fields.update(turn_near=fx.turn_near_mm, turn_far=fx.turn_far_mm, phase_eps=0,
                  forward_stop=fx.forward_stop_mm, relearn_progress=fx.relearn_progress_mm,
                  progress_scale=1)
    return _values_only(fields)


def _values_only(fields: dict) -> dict:
    """Arrays as (nested) tuples: the compiled kernel passes its constants to every inlined
    block by value, and a tuple that holds arrays is reference counted at each such call."""
    return {k: _as_tuple(v) if isinstance(v, np.ndarray) else v for k, v in fields.items()}


def _as_tuple(a: np.ndarray):
    return tuple(_as_tuple(row) for row in a) if a.ndim > 1 else tuple(a.tolist())


# The kernel's constants, one class each for the process's life: numba types a namedtuple by its
# class, and its on-disk cache (model.jit) finds a compiled kernel again only for the class it
# pickled by reference. The fields do not depend on the parameters' values.
FloatConstants = namedtuple("FloatConstants", _float_constant_values(DEFAULT, derive(DEFAULT)))
GoldenConstants = namedtuple("GoldenConstants", _golden_constant_values(derive(DEFAULT)))


def golden_constants(fx) -> GoldenConstants:
    """The golden kernel's constants for the derived parameters ``fx`` (the RTLs' ROMs and
    constants come from the same values)."""
    return GoldenConstants(**_golden_constant_values(fx))


_KERNELS: dict[str, object] = {}


def _kernel(backend: str):
    if backend not in _KERNELS:
        fx = derive(DEFAULT)
        if backend == "golden":
            from .golden import ARITH
            cls, values = GoldenConstants, _golden_constant_values(fx)
        else:
            from .reference import ARITH
            cls, values = FloatConstants, _float_constant_values(DEFAULT, fx)
        _KERNELS[backend] = make_kernel(ARITH, backend, cls.__name__, cls(**values))
    return _KERNELS[backend]


class Controller:
    """Common interface; use FloatController or GoldenController (or make_controller)."""
    backend = ""

    def __init__(self, *, params: ControllerParams = DEFAULT, seed: int = 0):
        if not isinstance(params, ControllerParams):
            raise TypeError(f"params must be a ControllerParams, not {params!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
        self.params = params
        self.seed = seed
        self.fixed = derive(params)
        self._run = _kernel(self.backend)
        self._moves = np.zeros(1, np.int64)
        self.hold = new_hold(self.fixed)

    # -- driving ---------------------------------------------------------------------------------
    def encode(self, frame: SensorFrame) -> np.ndarray:
        raise NotImplementedError

    def run_trace(self, frame: SensorFrame, n_ticks: int, *, actives: np.ndarray | None = None
                  ) -> np.ndarray:
        """Advance n_ticks with the same frame; the motor command after every tick.

        actives, if given, an int64 array (n_ticks, N_CLUSTERS) that receives each tick's
        active neuron of every cluster (-1: none)."""
        n_ticks = check_run(frame, n_ticks)
        out = np.zeros(n_ticks, np.int64)
        if actives is None:
            actives = _NO_RECORD
        elif actives.shape != (n_ticks, T.N_CLUSTERS) or actives.dtype != np.int64:
            raise ValueError(f"actives must be int64 of shape ({n_ticks}, {T.N_CLUSTERS})")
        self._call(frame, n_ticks, out, actives)
        return out

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        n_ticks = check_run(frame, n_ticks)
        if self._moves.size < n_ticks:
            self._moves = np.zeros(n_ticks, np.int64)
        self._call(frame, n_ticks, self._moves, _NO_RECORD)
        return Move(int(self._moves[n_ticks - 1]))

    def kernel_call(self, n_ticks: int) -> tuple:
        """``(kernel, args, mm_max)`` for a caller that runs the compiled kernel itself (the
        closed loop's compiled step, `sim.step`): ``encode_into(args[7], ..., mm_max)`` then
        ``kernel(*args)`` is ``run(frame, n_ticks)``, its movements in ``args[9]``. The
        arguments are the live state: they hold until the next reset."""
        n_ticks = check_ticks(n_ticks)
        nums, ints, log = self._buffers
        frame = np.zeros(N_FRAME, np.int64 if self.mm_max >= 0 else np.float64)
        return self._run, (nums, ints, log, self.hold, self._const_ints, self._const_nums,
                           self.class_table, frame, n_ticks, np.zeros(n_ticks, np.int64),
                           _NO_RECORD), self.mm_max

    def _call(self, frame, n_ticks, out, actives):
        nums, ints, log = self._buffers
        self._run(nums, ints, log, self.hold, self._const_ints, self._const_nums,
                  self.class_table, self.encode(frame), n_ticks, out, actives)

    def _reset_state(self, num, one) -> None:
        """The state after reset and the flat arrays the kernel is handed."""
        self.state, self._buffers = allocate(num, one, self.seed,
                                             away_first=bool(self.fixed.away_first))
        self._const_ints, self._const_nums = flatten_constants(self.consts)

    def tick(self, frame: SensorFrame) -> Move:
        return self.run(frame, 1)

    # -- reading ---------------------------------------------------------------------------------
    @property
    def ticks(self) -> int:
        return int(self.state.clock[0])

    def ase_na(self) -> np.ndarray:
        raise NotImplementedError

    def snapshot(self) -> dict[str, np.ndarray]:
        """Copies of every state array (for tests and plots)."""
        return {k: np.array(v) for k, v in self.state._asdict().items() if k != "log"}

    def active_names(self) -> dict[str, int]:
        return {name: int(self.state.active[c]) for c, (name, _, _) in enumerate(T.CLUSTERS)}

    def stats(self) -> dict:
        S = self.state
        ase = self.ase_na()
        counts = {"l2_left": int(S.cnt2[0]), "l2_right": int(S.cnt2[1]),
                  "l3_left": int(S.cnt3[0]), "l3_right": int(S.cnt3[1])}
        network = {"l2": [], "l3": []}
        for side, name in enumerate(("left", "right")):
            for pair, i in enumerate(S.map2[side]):
                if i >= 0:
                    network["l2"].append({"cluster": name, "index": int(i),
                                          "front": T.FRONT_LETTERS[pair // 3],
                                          "side": T.SIDE_LETTERS[side][pair % 3]})
            for code, i in enumerate(S.map3[side]):
                if i >= 0:
                    network["l3"].append({"cluster": name, "index": int(i),
                                          "orient": T.ORIENT_LETTERS[code // T.N_L2],
                                          "l2": int(code % T.N_L2)})
        network["l2"].sort(key=lambda e: (e["cluster"], e["index"]))
        network["l3"].sort(key=lambda e: (e["cluster"], e["index"]))
        situation = situations(network)
        learned = []
        for side, name in enumerate(("left", "right")):
            lo, hi = side * T.N_L3, side * T.N_L3 + int(S.cnt3[side])
            counts[f"l4_{name}"] = {"connected": hi - lo,
                                   "fired": int(S.l5_conn[lo:hi].sum()),
                                   "completed": int(S.complete[lo:hi].sum())}
            for j in range(lo, hi):
                if not S.l5_conn[j]:
                    continue
                move = Move.NONE
                if S.complete[j]:
                    for m, flag in enumerate((Move.FORWARD, Move.LEFT, Move.RIGHT)):
                        if not S.cut[j, m]:
                            move |= flag
                learned.append({"cluster": name, "index": j - lo,
                                "situation": situation.get((name, j - lo), "?"),
                                "move": move.label,
                                "ase": [float(a) for a in ase[j]],
                                "cut": [bool(c) for c in S.cut[j]],
                                "epochs": [int(e) for e in S.epoch[j]],
                                "complete": bool(S.complete[j])})
        ase_scale = 1.0 if self.backend == "float" else 2.0 ** -F_ASE
        r_scale = 1.0 if self.backend == "float" else 2.0 ** -F_TD
        log = []
        for row in S.log[:int(S.log_n[0])]:
            j = int(row[1])
            cluster = "left" if j < T.N_L3 else "right"
            log.append({"tick": int(row[0]), "cluster": cluster, "index": j % T.N_L3,
                        "situation": situation.get((cluster, j % T.N_L3), "?"),
                        "movement": T.L5_NAMES[int(row[2])], "epoch": int(row[3]),
                        "ase": float(row[4]) * ase_scale, "reward": float(row[5]) * r_scale})
        return {"layer_counts": counts, "learned": learned, "ase_log": log, "network": network}


def situations(network: dict) -> dict[tuple[str, int], str]:
    """(cluster, layer-4 index) -> the situation it stands for, in the paper's letters: the
    orientation (I, J, K), the front distance (D, E) and the side distance (A-C or F-H) of the
    layer-3 neuron that grew it (layer 4 neuron i is fed by layer-3 neuron i)."""
    l2 = {(e["cluster"], e["index"]): e["front"] + e["side"] for e in network["l2"]}
    return {(e["cluster"], e["index"]): e["orient"] + l2.get((e["cluster"], e["l2"]), "??")
            for e in network["l3"]}


class GoldenController(Controller):
    """The bit-exact fixed-point specification of the hardware."""
    backend = "golden"

    def __init__(self, *, params: ControllerParams = DEFAULT, seed: int = 0):
        super().__init__(params=params, seed=seed)
        self.consts = golden_constants(self.fixed)
        from .golden import CLASS_COLUMNS
        self.class_table = np.stack([getattr(self.fixed, col) for col in CLASS_COLUMNS], axis=1)
        self._reset_state(np.int64, ONE)
        self.mm_max = self.fixed.d_max_mm      # encode_into: whole mm

    def encode(self, frame: SensorFrame) -> np.ndarray:
        """Frame as the hardware sees it: distances in whole mm (rounded), sonar, side, vetoed."""
        mm = [min(int(round(d * 1000.0)), self.fixed.d_max_mm)
              for d in (frame.d_left, frame.d_front, frame.d_right)]
        return np.array(mm + [frame.closest_sonar, int(frame.follow), int(frame.vetoed)],
                        np.int64)

    def ase_na(self) -> np.ndarray:
        return self.state.ase / 2.0 ** F_ASE

    def real(self) -> dict[str, np.ndarray]:
        """State in real units, for comparison with the float reference."""
        S = self.state
        return {"x": S.tx / ONE, "y": S.ty / ONE, "u": S.tu / ONE, "ase": self.ase_na(),
                "r_prev": S.r_prev / 2.0 ** F_TD, "v_prev": S.v_prev / 2.0 ** F_TD,
                "membrane_norm": S.nv / 2.0 ** F_MEM}


class FloatController(Controller):
    """The paper's equations in double precision (the reference the golden model is held to)."""
    backend = "float"
    mm_max = -1                             # encode_into: metres as they are

    def __init__(self, *, params: ControllerParams = DEFAULT, seed: int = 0):
        super().__init__(params=params, seed=seed)
        self.consts = FloatConstants(**_float_constant_values(params, self.fixed))
        from .reference import CLASS_COLUMNS
        self.class_table = np.stack([getattr(self.consts, col) for col in CLASS_COLUMNS], axis=1)
        self._reset_state(np.float64, 1.0)

    def encode(self, frame: SensorFrame) -> np.ndarray:
        return np.array([frame.d_left, frame.d_front, frame.d_right,
                         frame.closest_sonar, int(frame.follow), int(frame.vetoed)], np.float64)

    def ase_na(self) -> np.ndarray:
        return np.array(self.state.ase)

    def real(self) -> dict[str, np.ndarray]:
        S = self.state
        return {"x": np.array(S.tx), "y": np.array(S.ty), "u": np.array(S.tu),
                "ase": np.array(S.ase), "r_prev": np.array(S.r_prev),
                "v_prev": np.array(S.v_prev)}


BACKENDS = {"float": FloatController, "golden": GoldenController}


def make_controller(backend: str, *, seed: int = 0,
                    params: ControllerParams = DEFAULT) -> Controller:
    try:
        cls = BACKENDS[backend]
    except KeyError:
        raise ValueError(f"unknown controller backend {backend!r}; known: {sorted(BACKENDS)}") from None
    return cls(params=params, seed=seed)
