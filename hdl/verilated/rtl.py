"""The Verilated controller behind the simulator's controller interface (backend "rtl").

`RtlController(design=)` loads the library of `hdl.verilated.build` (built or reused) and
drives the controller's ports through `harness.cpp`: one C call per ``run(frame, n_ticks)`` as a
rule, which clocks the model through the ticks (request, clock until ``done``, motor) without
waking Python. Everything else is read through the controller's readback port (``rb_addr`` /
``rb_data``), never from simulator internals:

* ``state``: every field of `model.controller.State` read back (shapes and dtypes as the golden
  model's), and the ASE log, which the hardware does not keep: after each harness call the
  episode fields (running, L4 neuron, movement, tick in epoch) are read, and a call stops before
  a tick that can end an epoch (running, tick + 1 = epoch_ticks, or a running forward and a
  frame at or below the forward stop, whose epoch count is read before the tick). That tick
  runs alone and is followed by reading ASE, epoch and r_prev (the reward of (12)/(13) that
  epoch used) of that (j, m), giving the golden log's tick, neuron, movement, epoch, ASE and r
  (its delta is not observable: NaN);
* ``stats()``: `model.controller.Controller.stats` itself, on that state.

The design is a lane controller (`hdl.designs.LaneDesign`: parameters, seed, lanes); the seed
is the controller seed (movement orders ROM), as `GoldenController(seed=)`.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from hdl import schedule
from hdl.controller import REGION, REGIONS, has_hold
from hdl.designs import LaneDesign
from model import controller as golden_controller
from model.blocks.learning import FORWARD
from model.controller import LOG_CAPACITY, GoldenController, State, check_run, initial_state
from model.fixed import F_ASE, ONE
from model.frame import N_FRAME, VETOED, Move, SensorFrame
from model.kernel import N_LOG_FIELDS

from .build import DEFAULT_DESIGN, EP_WATCH, WATCH, build_library

__all__ = ["RtlController"]

_P_U32 = ctypes.POINTER(ctypes.c_uint32)
_P_U64 = ctypes.POINTER(ctypes.c_uint64)


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


def _from_words(words: np.ndarray, signed: np.ndarray, width: int) -> np.ndarray:
    """Readback words as int64, those of signed regions (``signed``) sign-extended from the
    readback width."""
    vals = words.astype(np.int64)
    vals[signed & (vals >> (width - 1) & 1).astype(bool)] -= 1 << width
    return vals


def _load(path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    lib.snn_new.restype = ctypes.c_void_p
    lib.snn_new.argtypes = []
    lib.snn_free.argtypes = [ctypes.c_void_p]
    lib.snn_cycles.restype = ctypes.c_uint64
    lib.snn_cycles.argtypes = [ctypes.c_void_p]
    lib.snn_reset.restype = ctypes.c_int64
    lib.snn_reset.argtypes = [ctypes.c_void_p, ctypes.c_int64]
    lib.snn_read.restype = None
    lib.snn_read.argtypes = [ctypes.c_void_p, _P_U32, ctypes.c_int64, _P_U64]
    lib.snn_run.restype = ctypes.c_int64
    # the motor and cycle buffers by address (a call writes into them at an offset)
    lib.snn_run.argtypes = [ctypes.c_void_p] + [ctypes.c_int32] * N_FRAME + [
        ctypes.c_int64, ctypes.c_void_p, ctypes.c_void_p, _P_U32, ctypes.c_int64, _P_U64,
        ctypes.c_int64]
    return lib


class RtlController:
    """The controller RTL under Verilator: ``run(frame, n_ticks) -> Move``, ``state``,
    ``stats()``, ``readback(names)``; ``backend`` = "rtl"."""

    backend = "rtl"
    stats = golden_controller.Controller.stats          # the golden summary, on read-back state

    def __init__(self, *, design: LaneDesign = DEFAULT_DESIGN):
        if not isinstance(design, LaneDesign):
            raise TypeError(f"design must be an hdl.designs.LaneDesign (the lane controller's "
                            f"readback regions are read back), not {design!r}")
        self.design = design
        self.params, self.seed, self.lanes = design.params, design.seed, design.lanes
        self.fixed = design.fixed
        self.library = build_library(design=design)
        self._lib = _load(self.library.path)
        self._h = ctypes.c_void_p(self._lib.snn_new())
        self._template = initial_state(np.int64, ONE, self.seed,     # shapes of the golden state
                                       away_first=bool(self.fixed.away_first))
        # read after every harness call (`build.WATCH`): the episode fields, and for
        # `sim.probe` the active neuron of both layer-4 clusters
        self._watch_addrs = np.array([design.rb_address(name, i) for name, i in WATCH],
                                     np.uint32)
        self._watch_signed = np.array([REGION[name].signed for name, _ in WATCH], bool)
        self._watch = np.zeros(len(WATCH), np.uint64)   # after the last tick run
        self._ep = self._watch[:len(EP_WATCH)]
        self._max_cycles = 4 * design.max_cycles_per_tick + 64
        self._ep_args = (_ptr(self._watch_addrs, _P_U32), self._watch_addrs.size,
                         _ptr(self._watch, _P_U64), self._max_cycles)
        self._epoch_ticks = self.fixed.epoch_ticks
        self.harness_seconds = 0.0      # wall time inside the C harness (the Verilated model)
        self.reset()

    def __del__(self):
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._lib.snn_free(h)

    # -- driving ---------------------------------------------------------------------------------
    def reset(self) -> int:
        """Reset the RTL (and the log); returns the cycles ``busy`` stayed high: the INIT sweep
        and the one cycle the core is held in reset by the registered rst (rst_q)."""
        init = schedule.init_cycles(self.lanes)
        n = self._lib.snn_reset(self._h, 10 * init)
        if n != init + 1:
            raise RuntimeError(f"busy high for {n} cycles after reset, expected "
                               f"init_cycles({self.lanes}) + 1 = {init + 1}")
        self._ticks = 0
        self._motors = np.zeros(0, np.uint8)
        self._watch[:] = 0              # reset: no episode running (no tick run to probe)
        self._buffers(64)
        self._log: list[tuple] = []
        self._cached: tuple[int, State] | None = None
        self.last_cycles = np.zeros(0, np.uint32)
        return n

    encode = GoldenController.encode        # the hardware's frame: whole mm, clamped, sonar, side

    def run_trace(self, frame: SensorFrame, n_ticks: int) -> np.ndarray:
        """Advance n_ticks with the same frame; the motor command after every tick. The cycle
        count of every tick (request to ``done``) is left in ``last_cycles``."""
        n = check_run(frame, n_ticks)
        self._run([int(v) for v in self.encode(frame)], n)
        self.last_cycles = self._cycles[:n].copy()
        return self._motors[:n].astype(np.int64)

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        """The motor command after the last of n_ticks ticks with the same frame."""
        n = check_run(frame, n_ticks)
        self._run([int(v) for v in self.encode(frame)], n)
        self.last_cycles = self._cycles[:n].copy()
        return Move(int(self._motors[n - 1]))

    def _buffers(self, n: int) -> None:
        """The harness's output buffers for calls of up to n ticks, and their addresses (taken
        once: ctypes' data_as costs more than a short call)."""
        if self._motors.size < n:
            self._motors, self._cycles = np.zeros(n, np.uint8), np.zeros(n, np.uint32)
            self._at = (self._motors.ctypes.data, self._cycles.ctypes.data)

    def _stops(self, enc: list[int]) -> bool:
        """Whether the frame ends a learning forward (`LearningParams.forward_stop_m`)."""
        return 0 < self.fixed.forward_stop_mm and enc[1] <= self.fixed.forward_stop_mm

    def _run(self, enc: list[int], n: int) -> None:
        """n ticks with the encoded frame: motors and cycle counts into the buffers, and the ASE
        log of every epoch that ended.

        The episode fields are read after each harness call, and a call runs no further than
        the next tick that can end an epoch: the running epoch's last (its tick in epoch + 1 =
        epoch_ticks; an epoch that starts inside a call needs epoch_ticks more ticks), or with a
        frame at or below the forward stop, where a forward started in one tick ends in the
        next, every tick. A tick that ends an epoch runs alone, and its epoch's ASE, epoch count
        and r_prev are read after it; an epoch the forward stop ends is numbered by its count
        before the tick (the stop sets the count to its end). A vetoed frame's first tick runs
        alone, and the rest as a plain frame: a learning movement it finds running ends there
        unscored, with no log entry."""
        self._buffers(n)
        done = 0
        if enc[VETOED]:
            self._call(enc, 0, 1)
            enc = list(enc)
            enc[VETOED] = 0
            done = 1
        stops = self._stops(enc)
        while done < n:
            running, j, m, t = (int(v) for v in self._ep)
            stop = stops and running and m == FORWARD
            if running and (stop or t + 1 == self._epoch_ticks):
                before = int(self.readback([("epoch", j << 2 | m)])[0]) if stop else 0
                self._call(enc, done, 1)
                ase, epoch, r = (int(v) for v in self.readback(
                    [("ase", j << 2 | m), ("epoch", j << 2 | m), ("r_prev", j << 2 | m)]))
                if len(self._log) < LOG_CAPACITY:
                    self._log.append((self._ticks + done, j, m, before + 1 if stop else epoch,
                                      ase, r))
                done += 1
                continue
            free = 1 if stops else self._epoch_ticks - 1 - t if running else self._epoch_ticks
            k = min(n - done, free)
            self._call(enc, done, k)
            done += k
        self._ticks += n
        self._cached = None

    def _call(self, enc: list[int], at: int, k: int) -> None:
        """Ticks at..at+k-1 of the buffers with the encoded frame, one harness call; the
        episode fields read after the last."""
        t0 = time.perf_counter()
        rc = self._lib.snn_run(self._h, *enc, k, self._at[0] + at, self._at[1] + 4 * at,
                               *self._ep_args)
        self.harness_seconds += time.perf_counter() - t0
        if rc == -1:
            raise RuntimeError(f"RTL tick {self._ticks + at}: no done within {self._max_cycles} "
                               f"cycles")
        if rc == -2:
            raise RuntimeError(f"RTL tick {self._ticks + at}: overrun set")

    tick = golden_controller.Controller.tick

    # -- reading ---------------------------------------------------------------------------------
    @property
    def ticks(self) -> int:
        return self._ticks

    @property
    def cycles(self) -> int:
        """Clock cycles since construction (ticks, readbacks, resets)."""
        return int(self._lib.snn_cycles(self._h))

    def l4_watch(self, side: int) -> tuple[int, int]:
        """``(active, running)`` after the last tick run, as read after it: the active neuron
        of the layer-4 cluster of ``side`` (-1: none) and the episode's running flag."""
        words = _from_words(self._watch, self._watch_signed, self.library.rb_width)
        return int(words[len(EP_WATCH) + side]), int(words[0])

    def readback(self, items) -> np.ndarray:
        """rb_data of (region name, index) pairs, signed regions sign-extended, as int64."""
        return self.reader(items)()

    def reader(self, items):
        """A function of no arguments that reads back ``items`` as `readback` does, its buffers
        and pointers made once (for a read repeated every step: `sim.probe`)."""
        regions = [REGION[name] for name, _ in items]
        addrs = np.array([self.design.rb_address(name, i) for name, i in items], np.uint32)
        out = np.zeros(len(addrs), np.uint64)
        w = self.library.rb_width
        signed = np.array([r.signed for r in regions], bool)
        args = (self._h, _ptr(addrs, _P_U32), len(addrs), _ptr(out, _P_U64))

        def read() -> np.ndarray:
            self._lib.snn_read(*args)
            return _from_words(out, signed, w)
        return read

    def read_region(self, name: str) -> np.ndarray:
        """One state array through the readback port, in the golden array's shape."""
        r = REGION[name]
        idx = [row * r.stride + col for row in range(r.depth // r.stride)
               for col in range(r.columns)]
        flat = self.readback([(name, i) for i in idx])
        return flat.reshape(np.shape(getattr(self._template, name)))

    @property
    def state(self) -> State:
        """Every state variable read back (fresh after each run); the log as described above."""
        if self._cached is not None and self._cached[0] == self._ticks:
            return self._cached[1]
        fields = {r.name: self.read_region(r.name) for r in REGIONS if r.name in State._fields}
        log = np.full((LOG_CAPACITY, N_LOG_FIELDS), np.nan)
        for i, row in enumerate(self._log):
            log[i, :6] = row
        fields.update(log=log, log_n=np.array([len(self._log)], np.int64))
        missing = set(State._fields) - set(fields)
        if missing:
            raise RuntimeError(f"readback regions lack state fields {sorted(missing)}")
        S = State(**{k: fields[k] for k in State._fields})
        self._cached = (self._ticks, S)
        return S

    @property
    def hold(self) -> np.ndarray:
        """The protocol variants' state H (`GoldenController.hold`), read back; only in a build
        that has it (`hdl.controller.has_hold`)."""
        if not has_hold(self.fixed):
            raise AttributeError("this controller has no protocol variant that keeps state H")
        r = REGION["hold"]
        return self.readback([("hold", i) for i in range(r.depth)])

    def snapshot(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.state._asdict().items() if k != "log"}

    def ase_na(self) -> np.ndarray:
        return self.state.ase / 2.0 ** F_ASE
