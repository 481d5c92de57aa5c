"""The compiled closed-loop step (`sim.step`) against the loop's step-by-step path: the same run,
bit for bit, for both model backends, with and without the limiter; and its frame encoding
against the controllers' own ``encode``."""

import numpy as np
import pytest

from model.controller import GoldenController, FloatController, encode_into
from model.frame import N_FRAME, SensorFrame, Side
from sim.loop import run_experiment
from sim.world.limiter import Limiter
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S

LOGGED = ("x", "y", "heading_rad", "move", "driven", "d_left", "d_front", "d_right",
          "closest_sonar", "l4_learning")


# a wary limiter (0.75 m, 3 s ahead) vetoes within the runs' 40 s
WARY = dict(forward_speed=FORWARD_SPEED_M_S, turn_rate=TURN_RATE_RAD_S, clearance_m=0.75,
            horizon_s=3.0)


@pytest.mark.parametrize("arena, backend, limiter, seed", [
    ("exp1", "golden", True, 0), ("exp3", "golden", False, 7), ("exp1", "float", True, 3)])
def test_the_compiled_step_gives_the_step_by_step_run(arena, backend, limiter, seed):
    runs = [run_experiment(arena, backend, duration_s=40.0, seed=seed,
                           limiter=Limiter(**WARY) if limiter else False,
                           compiled_step=compiled) for compiled in (True, False)]
    fast, slow = runs
    assert set(fast.timing_s) == {"step", "physics", "other"}
    assert set(slow.timing_s) == {"sensing", "controller", "limiter", "physics", "other"}
    for name in LOGGED:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.collisions == slow.collisions and fast.min_clearance_m == slow.min_clearance_m
    assert fast.stats["ase_log"] == slow.stats["ase_log"]
    assert len(set(fast.move.tolist())) >= 3           # the controller did choose movements
    if limiter:
        assert np.count_nonzero(fast.move != fast.driven) > 0     # and the limiter vetoed


def test_compiled_encoding_is_the_controllers():
    golden, floating = GoldenController(seed=0), FloatController(seed=0)
    g = np.random.default_rng(4)
    # random distances, every half millimetre (Python's round: half to even) and the clamp
    values = np.concatenate([g.uniform(0.0, 2.5, 3000), np.arange(0, 2101) / 1000 + 0.0005])
    for i in range(values.size - 2):
        frame = SensorFrame(*values[i:i + 3], i % 16, Side(i % 2), vetoed=i % 3 == 0)
        for ctl, dtype in ((golden, np.int64), (floating, np.float64)):
            buf = np.zeros(N_FRAME, dtype)
            encode_into(buf, frame.d_left, frame.d_front, frame.d_right, frame.closest_sonar,
                        int(frame.follow), frame.vetoed, ctl.mm_max)
            np.testing.assert_array_equal(buf, ctl.encode(frame))
    assert golden.encode(SensorFrame(0.0005, 0.0015, 2.5, 0, Side.LEFT))[:3].tolist() == \
        [0, 2, golden.fixed.d_max_mm]


def test_a_pose_that_is_not_finite_is_refused():
    from sim.world.arena import load_arena
    from sim.loop import sensor_rng
    from sim.world.scan import Scanner
    from sim.world.sensors import Sensors
    from sim.step import CompiledStep
    arena = load_arena("exp1")
    step = CompiledStep(GoldenController(seed=0), Scanner(Sensors(), arena.walls, sensor_rng(0)),
                        Limiter(**WARY), period_ms=10, follow=1,
                        n_steps=2, forward_speed=0.1, turn_rate=0.15)
    with pytest.raises(ValueError, match="finite"):
        step(0, (1.0, float("nan"), 0.0))
    with pytest.raises(TypeError, match="model.controller.Controller"):
        CompiledStep(object(), None, None, period_ms=10, follow=1, n_steps=2,
                     forward_speed=0.1, turn_rate=0.15)
