"""The sequencer controller's RTL (`hdl.seq.SequencerController`) under Verilator against the
golden model: long streams, tick by tick.

The Verilated model is driven through the C harness of the lane controller's closed loop
(`hdl.verilated`: the same ports, the same readback latency), one C call per frame, so streams
of 20 000 ticks of 8 000-odd cycles each run in seconds. The streams are those of the lane
controller's regression (`cocotb_tests.stimulus`): the recorded closed-loop frames of
exp1 and random frames for the default parameters, random frames for the learning stress
configuration, with and without vetoed frames. Every tick: the motor command and the exact cycle count
(`SequencerController.cycles_per_tick`); every CHECK_EVERY ticks and at the end, the whole RAM
through the readback port against every golden state array (`Layout.state`). The cycle-level
protocol (busy, overrun, a reset mid-tick) is `cocotb_tests/test_seq_controller.py`'s.
"""

from __future__ import annotations

import ctypes
import os
import random

import numpy as np
import pytest

from cocotb_tests.stimulus import CONFIGS, SEED, closed_loop_frames, random_frames
from model.controller import GoldenController
from model.fixed import derive
from model.frame import SensorFrame

pytestmark = pytest.mark.xdist_group("test_seq_rtl")

TICKS = int(os.environ.get("SNN_SEQ_RTL_TICKS", "20000"))
CHECK_EVERY = 500


class Harness:
    """The Verilated sequencer controller of one configuration."""

    def __init__(self, config: str):
        from hdl.seq.controller import cycles_per_tick
        from hdl.seq.program import build
        from hdl.designs import SequencerDesign
        from hdl.verilated.build import build_library
        from hdl.verilated.rtl import _load
        params = CONFIGS[config]
        program, self.layout = build(fixed=derive(params), seed=SEED)
        self.cycles = cycles_per_tick(fixed=derive(params), seed=SEED)
        design = SequencerDesign(params=params, seed=SEED)
        self.lib = _load(build_library(design=design, quiet=True).path)
        self.h = ctypes.c_void_p(self.lib.snn_new())
        self.golden = GoldenController(params=params, seed=SEED)
        self.addrs = np.arange(self.layout.ram_used, dtype=np.uint32)
        init = program.slots["init"]
        assert self.lib.snn_reset(self.h, 4 * init) > init

    def __del__(self):
        self.lib.snn_free(self.h)

    def ram(self) -> np.ndarray:
        out = np.zeros(self.addrs.size, np.uint64)
        self.lib.snn_read(self.h, self.addrs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
                          self.addrs.size, out.ctypes.data_as(ctypes.POINTER(ctypes.c_uint64)))
        v = out.astype(np.int64)
        return np.where(v >> 47 & 1, v - (1 << 48), v)

    def mismatches(self) -> list[str]:
        """Where the RAM's state arrays and the golden model's differ (`Layout.diff`)."""
        return [str(d) for d in self.layout.diff(self.ram(), self.golden.state, self.golden.hold)]

    def stream(self, frames, n_ticks: int, *, veto_every: int = 0) -> dict:
        """The frames against the golden model; with ``veto_every``, every that many frames one
        that finds a learning movement running is vetoed (on its first tick)."""
        ticks, last, errors, vetoes = 0, 0, [], 0
        assert self.mismatches() == []
        cycles = set()
        for i, (step, mm, sonar, follow) in enumerate(frames):
            step = min(step, n_ticks - ticks)
            vetoed = bool(veto_every and i % veto_every == 0 and self.golden.state.ep[0])
            vetoes += vetoed
            want = self.golden.run_trace(SensorFrame(*(d / 1000.0 for d in mm), sonar, follow,
                                                     vetoed), step)
            motor = np.zeros(step, np.uint8)
            cyc = np.zeros(step, np.uint32)
            rc = self.lib.snn_run(self.h, *mm, sonar, follow, int(vetoed), step,
                                  motor.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)),
                                  cyc.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
                                  None, 0, None, 10 ** 6)
            assert rc == 0, f"tick {ticks}: harness error {rc}"
            cycles.update(int(c) for c in cyc)
            bad = np.flatnonzero(motor != want)
            if bad.size:
                errors.append(f"tick {ticks + int(bad[0])}: motor {motor[bad[0]]}, golden "
                              f"{want[bad[0]]}")
            ticks += step
            if ticks - last >= CHECK_EVERY or ticks == n_ticks:
                diff = self.mismatches()
                if diff:
                    errors.append(f"tick {ticks}: state differs in {diff}")
                last = ticks
            if ticks == n_ticks or len(errors) > 5:
                break
        assert not errors, errors
        assert ticks == n_ticks
        assert cycles == {self.cycles}, cycles          # the harness counts request to done
        S = self.golden.state
        return {"l3": int(S.cnt3.sum()), "l5": int(S.l5_conn.sum()),
                "complete": int(S.complete.sum()), "cut": int(S.cut.sum()),
                "epochs": int(S.log_n[0]), "vetoes": vetoes}


def test_closed_loop_frames():
    grown = Harness("default").stream(closed_loop_frames(TICKS), TICKS)
    assert grown["l5"] > 0 and grown["epochs"] > 0, grown


def test_random_frames():
    h = Harness("default")
    grown = h.stream(random_frames(random.Random(1), h.golden.fixed.d_max_mm), TICKS)
    assert grown["l3"] > 0, grown


def test_learning_stress():
    h = Harness("learning_stress")
    grown = h.stream(random_frames(random.Random(1), h.golden.fixed.d_max_mm), TICKS)
    assert grown["complete"] > 0 and grown["cut"] > 0, grown


def test_vetoed_frames():
    """The learning stress stream with every seventh frame vetoed when a learning movement
    runs: each such movement ends unscored and cut, in the RAM as in the golden model."""
    h = Harness("learning_stress")
    grown = h.stream(random_frames(random.Random(2), h.golden.fixed.d_max_mm), TICKS,
                     veto_every=7)
    assert grown["vetoes"] >= 5 and grown["cut"] > 0, grown
