"""LearningParams.forward_stop_m (0.7 m by default): a learning forward whose dfront falls to the
stop distance ends on that tick, cut. Checked on both models' state after every tick of an open-loop
stream in which the front distance is sometimes below the stop: no learning forward runs with
the front at or below it (one that starts there ends on the next tick), each stop scores the
epoch (one TD log entry on that tick), leaves the movement finished (its epoch count at
`epochs`) and cut, and the command not forward; without the stop the same stream has learning forwards
there (the check can fail)."""

import random
from dataclasses import replace

import pytest

from model.controller import make_controller
from model.frame import Move, SensorFrame, Side
from model.params import DEFAULT

STOP_M = 0.3
# 200-ms epochs and a 100-ms hold, so that many layer-4 neurons learn within the stream
FAST = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100))


def _params(stop_m: float):
    return replace(FAST, learning=replace(FAST.learning, forward_stop_m=stop_m))


def _frames(seed: int, n: int):
    """n ticks: front and follow-side distances inside their classes, the front sometimes below
    the stop, held 0.3-3 s, the closest sonar around the right side pair."""
    rng = random.Random(seed)
    while n > 0:
        hold = min(n, rng.randrange(300, 3000))
        yield SensorFrame(d_left=2.0, d_front=rng.choice((0.2, 0.25, 0.6, 1.3, 2.0)),
                          d_right=rng.choice((0.7, 1.05, 1.4)),
                          closest_sonar=rng.choice((5, 6, 7, 8, 9, 10)), follow=Side.RIGHT), hold
        n -= hold


def _run(backend: str, stop_m: float, n: int = 120_000):
    """Over the ticks with the front at or below STOP_M: how many a learning forward ran through
    (running before and after it: one that starts on such a tick ends on the next), and per
    learning forward that ended on one (its epoch count at `epochs`, TD entries logged on that
    tick, the command forward, its forward connection cut)."""
    c = make_controller(backend, params=_params(stop_m), seed=1)
    S, epochs = c.state, FAST.learning.epochs
    running_forward, stops = 0, []
    for frame, hold in _frames(seed=5, n=n):
        near = frame.d_front <= STOP_M
        for _ in range(hold):
            was = bool(S.ep[0]) and int(S.ep[2]) == 0
            j, logged = int(S.ep[1]), int(S.log_n[0])
            move = c.tick(frame)
            now = bool(S.ep[0]) and int(S.ep[2]) == 0
            if near:
                running_forward += now and was
                if was and not now:
                    stops.append((int(S.epoch[j, 0]) == epochs, int(S.log_n[0]) - logged,
                                  Move.FORWARD in Move(move), int(S.cut[j, 0]) == 1))
    return running_forward, stops


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_no_learning_forward_at_the_stop(backend):
    running, stops = _run(backend, STOP_M)
    assert running == 0
    assert len(stops) >= 5
    assert all(finished and logged == 1 and not forward and cut
               for finished, logged, forward, cut in stops)


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_without_the_stop_forwards_run_near_the_wall(backend):
    running, _ = _run(backend, 0.0)
    assert running > 1000


@pytest.mark.parametrize("value", [-0.1, 1.0, True, "0.3"])
def test_bad_stop_distance(value):
    with pytest.raises(ValueError, match="forward_stop_m"):
        replace(DEFAULT.learning, forward_stop_m=value)
