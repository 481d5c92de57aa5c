"""The Verilated controller in the closed loop (backend "rtl") against the golden model.

The library is built into build/rtl/ on first use (about 35 s) and reused while the Verilog is
unchanged. The main test runs 60 model seconds of exp1 with `sim.verification.cosim.Lockstep`
(per-tick motor and cycle count, the full state through the readback port every 100 ticks), then the
plain "rtl" and "golden" backends, and compares their run files."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from model.frame import SensorFrame

# the module fixture is built once: every test of this module in one xdist process
pytestmark = pytest.mark.xdist_group("test_rtl_loop")

DURATION_S = 60.0


@pytest.fixture(scope="module")
def rtl_library():
    from hdl.verilated.build import build_library
    return build_library()


def test_verilog_is_the_regressions(rtl_library):
    """The loop's Verilog is the cocotb regression's (its default build, seed 0, at the loop's
    P = 4 lanes) but for the module name."""
    from amaranth.back import verilog

    from cocotb_tests.stimulus import make_controller
    from hdl.verilated.build import LANES
    from hdl.verilated.toolchain import TIMESCALE
    assert rtl_library.path.exists()
    theirs = f"`timescale {TIMESCALE[0]} / {TIMESCALE[1]}\n" + verilog.convert(
        make_controller("default", LANES), name="controller", emit_src=False)
    assert rtl_library.verilog.read_text() == theirs


def test_closed_loop_equals_golden(rtl_library, tmp_path):
    from sim.verification.cosim import Lockstep, compare_runs
    from sim.loop import run_experiment
    from sim.output.files import write_run
    lock = Lockstep(seed=0, state_every=100)
    r = run_experiment("exp1", lock, duration_s=DURATION_S, seed=0)
    t = lock.tally
    assert t.ticks == int(DURATION_S * 1000)
    assert t.state_compares >= t.ticks // 100
    assert t.mismatches == 0, t.errors
    assert t.replayed_steps > 0            # growth steps were checked tick by tick
    # the run must have exercised growth and learning for the comparison to mean something
    counts = r.stats["layer_counts"]
    assert counts["l3_left"] + counts["l3_right"] > 0 and r.stats["ase_log"], counts

    runs = {}
    for backend in ("rtl", "golden"):
        res = run_experiment("exp1", backend, duration_s=DURATION_S, seed=0)
        runs[backend] = write_run(res, tmp_path)
    assert runs["rtl"].name == "exp1-rtl"
    assert compare_runs(runs["rtl"], runs["golden"]) == []
    assert compare_runs(write_run(r, tmp_path / "lockstep"), runs["golden"]) == []


def test_compare_runs_sees_differences(tmp_path):
    from sim.verification.cosim import compare_runs
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        (d / "trajectory.csv").write_text("t\n0\n")
        (d / "summary.json").write_text(json.dumps({"collisions": 0, "wall_seconds": 1.0}))
    (b / "summary.json").write_text(json.dumps({"collisions": 0, "wall_seconds": 2.0}))
    assert compare_runs(a, b) == []
    (b / "summary.json").write_text(json.dumps({"collisions": 1, "wall_seconds": 2.0}))
    (b / "trajectory.csv").write_text("t\n1\n")
    assert compare_runs(a, b) == ["trajectory.csv differs", "summary.json differs in 'collisions'"]


def test_readback_and_reset(rtl_library):
    """State after reset and after ticks equals the golden state; reset restores it."""
    from hdl.verilated.build import DEFAULT_DESIGN
    from hdl.verilated.rtl import RtlController
    from model.controller import GoldenController
    r = RtlController(design=replace(DEFAULT_DESIGN, seed=3, lanes=1))     # also P = 1
    g = GoldenController(seed=3)
    fresh = g.snapshot()
    assert all(np.array_equal(r.snapshot()[k], v) for k, v in fresh.items())
    frame = SensorFrame(0.5, 1.2, 2.4, 3, 0)
    assert list(r.run_trace(frame, 500)) == list(g.run_trace(frame, 500))
    after = g.snapshot()
    assert all(np.array_equal(r.snapshot()[k], v) for k, v in after.items())
    assert not np.array_equal(after["nv"], fresh["nv"])
    r.reset()
    assert r.ticks == 0
    assert all(np.array_equal(r.snapshot()[k], v) for k, v in fresh.items())


def test_bad_arguments():
    from hdl.designs import LaneDesign, SequencerDesign
    from hdl.verilated.rtl import RtlController
    from sim.verification.cosim import Lockstep
    with pytest.raises(ValueError, match="-1"):
        LaneDesign(seed=-1)
    with pytest.raises(TypeError, match="params"):
        LaneDesign(params={})
    with pytest.raises(ValueError, match="lanes"):
        LaneDesign(lanes=0)
    with pytest.raises(TypeError, match="LaneDesign"):
        RtlController(design=SequencerDesign())
    with pytest.raises(ValueError, match="state_every"):
        Lockstep(state_every=0)


def test_bad_run_arguments(rtl_library):
    from hdl.verilated.rtl import RtlController
    r = RtlController()
    with pytest.raises(ValueError, match="n_ticks"):
        r.run_trace(SensorFrame(1.0, 1.0, 1.0, 0, 0), 0)
    with pytest.raises(TypeError, match="frame"):
        r.run((1.0, 1.0, 1.0, 0, 0), 1)


def test_lockstep_compares_the_variants_state(rtl_library):
    """A divergence in the protocol variants' state H alone is a state mismatch."""
    from sim.verification.cosim import Lockstep
    lock = Lockstep(seed=0, state_every=1000)
    frame = SensorFrame(2.0, 2.0, 1.0, 7, 1)
    lock.run(frame, 50)
    lock.compare_state()
    assert lock.tally.state_mismatches == 0
    lock.golden.hold[2] += 1          # the left cluster's hold counter
    lock.compare_state()
    assert lock.tally.state_mismatches == 1 and "hold" in lock.tally.errors[-1]


def test_host_log_with_calls_of_any_length(rtl_library):
    """The RTL's host ASE log is read after each harness call, a call stopping before a tick
    that can end an epoch. Given the frames of a 120-s golden exp1 run replayed open loop in
    calls of 1-37 ticks (each step's 10 ticks cut at random points, every seventh frame held
    for 37), now and then while a forward runs, a frame at the forward stop, and in the last
    quarter, while any learning movement runs, a vetoed frame (vetoed for its first call), the
    log, the state and every motor command equal the golden model's."""
    from model.blocks.learning import FORWARD
    from model.state import EP_MOVEMENT, EP_RUNNING
    from sim.loop import run_experiment
    from sim.verification.cosim import Lockstep
    r = run_experiment("exp1", "golden", duration_s=120.0, seed=0)
    lock = Lockstep(seed=0, state_every=100, lanes=4)
    rng = np.random.default_rng(3)
    stop_mm, follow, stops = lock.golden.fixed.forward_stop_mm, int(r.arena.follow), 0
    vetoes = 0
    for k in range(r.x.size):
        frame = SensorFrame(r.d_left[k], r.d_front[k], r.d_right[k], int(r.closest_sonar[k]),
                            follow)
        ep = lock.golden.state.ep
        if ep[EP_RUNNING] and ep[EP_MOVEMENT] == FORWARD and rng.random() < 0.01:
            frame = replace(frame, d_front=stop_mm / 1000.0 - 0.05)
        stops += bool(ep[EP_RUNNING] and ep[EP_MOVEMENT] == FORWARD
                      and lock.golden.encode(frame)[1] <= stop_mm)
        vetoed = bool(ep[EP_RUNNING]) and 4 * k >= 3 * r.x.size and rng.random() < 0.06
        vetoes += vetoed
        ticks = 37 if k % 7 == 6 else 10
        cuts = sorted(set(rng.integers(1, ticks, size=rng.integers(0, 3)).tolist()))
        for i, n in enumerate(np.diff([0, *cuts, ticks])):
            lock.run(replace(frame, vetoed=vetoed and i == 0), int(n))
    lock.compare_state()
    assert lock.tally.mismatches == 0, lock.tally.errors
    assert stops >= 3 and vetoes >= 3 and lock.golden.state.log_n[0] >= 20, \
        (stops, vetoes, lock.golden.state.log_n)
