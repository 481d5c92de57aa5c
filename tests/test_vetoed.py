"""A vetoed learning movement is not scored (`model.blocks.learning`, the frame's ``vetoed``).

On an open-loop stream in which some frames say that the last command was vetoed, checked on
both models' state at every such frame that finds a learning movement running: the movement's
epoch ends on that tick with no TD update (no log entry, its ASE as it was), it is finished and
cut, the episode does not go on with it, and the command does not hold it. Before each of them
the movement was neither finished nor cut, so the check can fail. ``vetoed`` concerns the
frame's first tick only: n ticks with a vetoed frame are one vetoed tick and n - 1 plain ones."""

import random
from dataclasses import replace

import numpy as np
import pytest

from model.controller import make_controller
from model.frame import Move, SensorFrame, Side
from model.params import DEFAULT

# 200-ms epochs and a 100-ms hold, so that many layer-4 neurons learn within the stream
FAST = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100))


def _frames(seed: int, n: int):
    """n ticks of frames held 0.3-3 s (distances inside their classes, the closest sonar around
    the right side pair), and in between single vetoed ticks, one in 200."""
    rng = random.Random(seed)
    while n > 0:
        hold = min(n, rng.randrange(300, 3000))
        frame = SensorFrame(d_left=2.0, d_front=rng.choice((0.6, 1.3, 2.0)),
                            d_right=rng.choice((0.7, 1.05, 1.4)),
                            closest_sonar=rng.choice((5, 6, 7, 8, 9, 10)), follow=Side.RIGHT)
        for _ in range(hold):
            yield replace(frame, vetoed=rng.random() < 1 / 200)
        n -= hold


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_a_vetoed_learning_movement_is_not_scored(backend):
    c = make_controller(backend, params=FAST, seed=1)
    S, epochs = c.state, FAST.learning.epochs
    checked = 0
    for frame in _frames(seed=5, n=120_000):
        running, j, m = bool(S.ep[0]), int(S.ep[1]), int(S.ep[2])
        before = (int(S.log_n[0]), float(S.ase[j, m]), int(S.epoch[j, m]), int(S.cut[j, m]))
        window_closes = int(S.motor[1]) == 1     # a layer-5 window latching this tick
        move = Move(c.tick(frame))
        if not (frame.vetoed and running):
            continue
        checked += 1
        logged, ase, epoch, cut = before
        assert epoch < epochs and cut == 0
        assert int(S.log_n[0]) == logged and float(S.ase[j, m]) == ase
        assert int(S.epoch[j, m]) == epochs and int(S.cut[j, m]) == 1
        assert not (S.ep[0] and int(S.ep[1]) == j and int(S.ep[2]) == m)
        # the episode's latch is cleared; only a layer-5 window closing on this tick, with the
        # movement's spikes in it from before the cut, can command it again
        assert window_closes or not Move(1 << m) & move
    assert checked >= 20


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_vetoed_concerns_the_first_tick(backend):
    """Wherever the stream stands, 7 ticks of a vetoed frame leave the state that one vetoed
    tick and 6 plain ones leave."""
    a, b = (make_controller(backend, params=FAST, seed=1) for _ in range(2))
    for k, frame in enumerate(_frames(seed=5, n=40_000)):
        a.tick(frame)
        b.tick(frame)
        if k % 997 == 0:
            vetoed = replace(frame, vetoed=True)
            a.run(vetoed, 7)
            b.tick(vetoed)
            b.run(replace(frame, vetoed=False), 6)
            for x, y in zip(a.state, b.state):
                np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("value", [1, "yes", None])
def test_vetoed_must_be_a_bool(value):
    with pytest.raises(ValueError, match="vetoed"):
        SensorFrame(1.0, 1.0, 1.0, 0, Side.LEFT, vetoed=value)
