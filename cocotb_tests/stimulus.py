"""The stimulus of the controller regressions (`cocotb_tests.test_controller`, the sequencer's
in `cocotb_tests.test_seq_controller`, `tests.test_seq_program`, `tests.test_seq_rtl`): the
parameter configurations they are built for (`CONFIGS`), the controller of a configuration, and
the two frame streams, the recorded sensor frames of a closed-loop golden run on exp1
(`closed_loop_frames`) and random situations (`random_frames`).
"""

from __future__ import annotations

import random
from dataclasses import replace

from hdl.controller import Controller
from hdl.verilated.build import CLOCK_BITS
from model.controller import GoldenController
from model.fixed import derive
from model.frame import N_SONARS, SensorFrame
from model.params import DEFAULT, paper_protocol
from sim.world.laser import FRONT_OF_BODY_M

SEED = 0                  # controller seed (movement orders), also the closed-loop run's seed
FRAME_TICKS = 10          # sim.loop: one sensor frame per 10 ms physics step

# The controller's parameters, and a learning stress test (40-ms epochs, eta = 120 nA) in which
# neurons complete, every cut rule fires and ASE saturates at 0 and at 255 nA within 15 000
# ticks (with the real parameters saturation never happens, and in the 40-s closed loop no
# neuron completes: a movement's three epochs take 12 s; one connection is cut)
CONFIGS = {
    "default": DEFAULT,
    # with the variants off (`paper_protocol`), so the RTL without them stays verified too
    "learning_stress": replace(paper_protocol(), learning=replace(paper_protocol().learning,
                                                                  epoch_ms=40, eta_na=120.0)),
}
# Every protocol variant on (docs/learning.md: hysteresis 2048, winner-change interruption,
# 300-ms hold, regime from the start, relearning, the turn scored on its change),
# with 500-ms epochs, eta 120 nA and relearning after 200 ms, so that every variant acts within
# either stream (golden counts at seed 0 / stimulus seed 1: closed loop, 30 000 ticks, 2
# winner-change marks, 2 interruptions, 14 delayed starts, 2 relearnings, 2 latched regimes, 11
# turns scored from a start value other than 6; random, 25 000 ticks, 4, 3, 17, 1, 2, 17).
# With 40-ms epochs a layer-4 winner never changes within an episode; longer ones complete no
# neuron to relearn.
# (15) and the turn regimes are pinned at the paper's (160 ms at zero, 0.9 / 1.1 m, also the
# defaults'): with 159 ms and 0.95 / 1.15 m no turn epoch of the closed-loop stream ends on a
# regime other than its latched one, in 45 000 ticks. The activity trace (512 ms) and the
# forward stop (0.4 m) are pinned too: with the defaults' 256 ms and 0.5 m the random stream
# relearns no neuron and latches no regime other than the tick's.
CONFIGS["variants"] = replace(
    DEFAULT, activity=replace(DEFAULT.activity, hysteresis=2048, decay_shift=9),
    receptors=replace(DEFAULT.receptors, isi_at_zero_ms=160.0),
    learning=replace(DEFAULT.learning, epoch_ms=500, eta_na=120.0,
                     interrupt_on_winner_change=True, start_hold_ms=300, regime_from_start=True,
                     relearn_after_ms=200, turn_from_start=True, turn_near_m=0.9,
                     turn_far_m=1.1, forward_stop_m=0.4))
# The same with hysteresis 8: with 2048 a challenger's trace never exceeds the incumbent's by
# exactly the hysteresis (it passes it by a spike's increment), so the comparison's boundary
# case is never decided; with 8 it is (3 times in the first 10 000 random ticks at stimulus
# seed 1). It also scores the turn rewards against the layer-1 regime (regime_from_layer1, off
# in the best combination, docs/learning.md)
CONFIGS["variants_boundary"] = replace(
    CONFIGS["variants"], activity=replace(CONFIGS["variants"].activity, hysteresis=8),
    learning=replace(CONFIGS["variants"].learning, regime_from_layer1=True))


def golden(name: str) -> GoldenController:
    """A fresh golden model of configuration ``name``."""
    return GoldenController(params=CONFIGS[name], seed=SEED)


def make_controller(name: str = "default", lanes: int = 1) -> Controller:
    """The lane controller of configuration ``name`` at ``lanes`` lanes."""
    return Controller(fixed=derive(CONFIGS[name]), seed=SEED, clock_bits=CLOCK_BITS, lanes=lanes)


# the closed-loop stimulus drives the robot at 0.2 m/s and 0.3 rad/s, four times
# sim.world.robot's defaults, without the safety limiter (sim.world.limiter): more changes of
# situation per tick to compare; the front is read from the body (the stream the variants'
# counts above were taken on)
STIMULUS_SPEEDS = {"forward_speed": 0.2, "turn_rate": 0.3}
STIMULUS_FRONT_OFFSET_M = FRONT_OF_BODY_M


def closed_loop_frames(n_ticks: int, name: str = "default"):
    """exp1, golden backend with configuration ``name``, seed SEED, the robot at
    STIMULUS_SPEEDS, the front at STIMULUS_FRONT_OFFSET_M: the recorded per-step sensor frames
    (mm, as encoded)."""
    from sim.loop import run_experiment
    from sim.world.laser import Laser
    from sim.world.sensors import Sensors
    steps = -(-n_ticks // FRAME_TICKS)
    r = run_experiment("exp1", golden(name), duration_s=steps * FRAME_TICKS / 1000.0, seed=SEED,
                       period_ms=FRAME_TICKS, limiter=False,
                       sensors=Sensors(laser=Laser(front_offset_m=STIMULUS_FRONT_OFFSET_M)),
                       **STIMULUS_SPEEDS)
    g = GoldenController(seed=SEED)
    follow = int(r.arena.follow)
    for k in range(r.steps):
        frame = SensorFrame(float(r.d_left[k]), float(r.d_front[k]), float(r.d_right[k]),
                            int(r.closest_sonar[k]), follow)
        mm = tuple(int(v) for v in g.encode(frame)[:3])
        yield FRAME_TICKS, mm, int(r.closest_sonar[k]), follow


def random_frames(rng: random.Random, d_max: int):
    """Situations held 10 ms to 9 s (frames of 10 ticks with jitter, sometimes 1-tick frames),
    distances 0..2047 (above d_max clamped), sonar changes, follow-side changes."""
    over = (1 << d_max.bit_length()) - 1
    while True:
        hold = rng.choice((1, 10, 10, 100, 300)) * rng.randrange(1, 30)
        base = [rng.randrange(0, d_max + 1) for _ in range(3)]
        if rng.random() < 0.2:
            base[rng.randrange(3)] = rng.choice((0, d_max, over))
        sonar = rng.randrange(N_SONARS)
        follow = rng.randrange(2) if rng.random() < 0.3 else 0
        step = 1 if rng.random() < 0.1 else FRAME_TICKS
        for _ in range(0, hold, step):
            mm = tuple(min(over, max(0, b + rng.randrange(-30, 31))) for b in base)
            if rng.random() < 0.05:
                sonar = rng.randrange(N_SONARS)
            yield step, mm, sonar, follow
