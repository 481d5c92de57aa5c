"""LearningParams.turn_from_start (on by default): a turn epoch is scored on the change of (13)'s
value since its movement (re)started, 6 + value now - value at the start, clamped to 0..7, and a
starting turn's r(S0) is that of 6; restated here from that rule, in both models (they run the
shared protocol block)."""

import random
from dataclasses import replace

import pytest

from model.blocks.learning import FORWARD, HOLD_REGIME, HOLD_VALUE
from model.blocks.receptors import turn_regime, turn_value
from model.controller import make_controller
from model.frame import SensorFrame, Side
from model.golden import td as golden_td
from model.params import DEFAULT, paper_protocol
from model.reference import td as float_td

# 200-ms epochs and a 100-ms hold, so that many movements start within a short stream
PARAMS = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100))


def frames(seed: int, n: int):
    """n frames: distances around the regime bounds held 1-3 s, the closest sonar around the
    right side pair changing every 50-400 ms within them."""
    rng = random.Random(seed)
    while n > 0:
        side, front = rng.uniform(0.6, 1.4), rng.uniform(0.5, 2.0)
        for _ in range(rng.randrange(3, 20)):
            hold = min(n, rng.randrange(50, 400))
            yield SensorFrame(d_left=2.0, d_front=front, d_right=side,
                              closest_sonar=rng.choice((5, 6, 7, 8, 9, 10)),
                              follow=Side.RIGHT), hold
            n -= hold
            if n == 0:
                return


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_turns_are_scored_on_the_change_since_their_start(backend):
    c = make_controller(backend, params=PARAMS, seed=0)
    td = golden_td if backend == "golden" else float_td
    ideal = (c.consts.turn_ideal_toward, c.consts.turn_ideal_away)
    starts = scored = moved = 0
    for frame, hold in frames(seed=3, n=60_000):
        enc = c.encode(frame)
        for _ in range(hold):
            running, n_log = c.state.ep[0], int(c.state.log_n[0])
            regime = c.hold[HOLD_REGIME] if running else turn_regime(enc, c.consts)
            value = turn_value(frame.closest_sonar, int(frame.follow), regime, *ideal)
            at_start = int(c.hold[HOLD_VALUE])
            c.tick(frame)
            if running and c.state.log_n[0] > n_log and c.state.log[n_log, 2] != FORWARD:
                want = td.reward(1, enc, min(7, max(0, 6 + value - at_start)), c.consts)
                assert c.state.log[n_log, 5] == want, (c.ticks, value, at_start)
                scored += 1
                moved += value != at_start
            if not running and c.state.ep[0]:
                starts += 1
                assert c.hold[HOLD_VALUE] == value, c.ticks
                m = int(c.state.ep[2])
                j = int(c.state.ep[1])
                if m != FORWARD and c.state.epoch[j, m] == 0:
                    assert c.state.r_prev[j, m] == td.reward(1, enc, 6, c.consts)
    assert starts >= 10 and scored >= 10 and moved >= 3, (starts, scored, moved)


def test_on_by_default_off_in_the_paper_protocol():
    assert DEFAULT.learning.turn_from_start is True
    assert paper_protocol().learning.turn_from_start is False
