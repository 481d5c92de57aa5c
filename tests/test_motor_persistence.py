"""MotorParams.persist_until_layer1_change (off by default): Sec. III-F's "that movement continues
until the robot senses a change in the environment that will cause a change in the active layer
1 neurons. Additional spikes from layer 5 neurons are not required for repeated movement to
continue". Restated here from that sentence and checked on the command stream of both models:
outside a learning movement the command changes only after layer 1 has changed since it was
set, and with stop_at_layer1_change it falls to NONE on the tick layer 1 changes."""

import random
from dataclasses import replace

import numpy as np
import pytest

from model import topology as T
from model.controller import make_controller
from model.frame import SensorFrame, Side
from model.params import DEFAULT, MotorParams

L1 = [T.L1_CLUSTERS[i] for i in range(4)]
# 200-ms epochs and a 100-ms hold, so that many layer-4 neurons complete within the stream
FAST = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100))


def _params(persist: bool, stop: bool = False):
    return replace(FAST, motor=MotorParams(persist_until_layer1_change=persist,
                                           stop_at_layer1_change=stop))


def _frames(seed: int, n: int):
    """n ticks of frames: the follow-side and front distances inside the classes, away from
    their boundaries (where the two models' layer-1 neurons may differ by one spike), held
    0.3-3 s, the closest sonar around the right side pair."""
    rng = random.Random(seed)
    while n > 0:
        hold = min(n, rng.randrange(300, 3000))
        yield SensorFrame(d_left=2.0, d_front=rng.choice((0.6, 1.3, 2.0)),
                          d_right=rng.choice((0.7, 1.05, 1.4)),
                          closest_sonar=rng.choice((5, 6, 7, 8, 9, 10)), follow=Side.RIGHT), hold
        n -= hold


def _stream(backend: str, params, n: int = 120_000):
    """Per tick: the command, whether a learning movement ran, the active layer-1 neurons."""
    c = make_controller(backend, params=params, seed=1)
    moves, learning, l1 = [], [], []
    for frame, hold in _frames(seed=5, n=n):
        for _ in range(hold):
            moves.append(int(c.tick(frame)))
            learning.append(bool(c.state.ep[0]))
            l1.append(tuple(int(c.state.active[k]) for k in L1))
    return np.array(moves), np.array(learning), l1


def _violations(moves, learning, l1):
    """Outside learning movements (whose layer 1 at the start the stream does not show): the
    command changes made while layer 1 was as when the command was last set (the rule forbids
    them), all command changes, and the command before and on each tick on which layer 1
    changed from what it was when the command was set."""
    bad, changes, l1_events = 0, 0, []
    set_at = None                     # layer 1 when the command was last set, while unchanged
    for t in range(1, len(moves)):
        if learning[t] or learning[t - 1]:
            set_at = None
            continue
        if set_at is not None and l1[t] != set_at:
            l1_events.append((moves[t - 1], moves[t]))
            changes += moves[t] != moves[t - 1]
            set_at = None
        elif moves[t] != moves[t - 1]:
            changes += 1
            bad += set_at is not None
            set_at = l1[t] if moves[t] else None    # NONE is no movement that could persist
    return bad, changes, l1_events


@pytest.fixture(scope="module")
def streams():
    return {(b, p, s): _stream(b, _params(p, s)) for b in ("golden", "float")
            for p, s in ((False, False), (True, False), (True, True))}


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_the_movement_changes_only_after_layer1_changes(streams, backend):
    bad, changes, events = _violations(*streams[backend, True, False])
    assert changes >= 20 and len(events) >= 20, (changes, len(events))
    assert bad == 0
    # kept: at the change itself the movement goes on
    assert all(before == after for before, after in events)
    # off (the latch until the next layer-5 window): the same stream breaks the rule
    bad_off, changes_off, _ = _violations(*streams[backend, False, False])
    assert changes_off >= 20 and bad_off >= 5, (bad_off, changes_off)


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_stop_ends_the_movement_when_layer1_changes(streams, backend):
    bad, changes, events = _violations(*streams[backend, True, True])
    assert bad == 0 and changes >= 20
    stopped = [after for before, after in events if before != 0]
    assert len(stopped) >= 20 and all(after == 0 for after in stopped)


@pytest.mark.parametrize("persist, stop", [(False, False), (True, False), (True, True)])
def test_golden_and_float_agree(streams, persist, stop):
    g, f = streams["golden", persist, stop], streams["float", persist, stop]
    same_l1 = np.array([a == b for a, b in zip(g[2], f[2])])
    assert same_l1.mean() >= 0.99
    # identical commands until layer 1 first differs (by a spike's timing), and after it on
    # nearly every tick: a layer-1 difference of a few ticks can decide whether a movement was
    # released, and so which of two layer-5 windows latches
    first = int(np.argmin(same_l1)) if not same_l1.all() else len(same_l1)
    assert first > 10_000
    assert np.array_equal(g[0][:first], f[0][:first])
    assert np.mean(g[0] == f[0]) >= (0.99 if not persist else 0.97)


def test_stop_needs_persist_and_the_rtl_refuses_it():
    with pytest.raises(ValueError, match="persist_until_layer1_change"):
        MotorParams(stop_at_layer1_change=True)
    with pytest.raises(ValueError, match="persist_until_layer1_change"):
        MotorParams(persist_until_layer1_change=1)
    from hdl.controller import Controller
    from hdl.seq.program import build
    from model.fixed import derive
    fx = derive(_params(True))
    with pytest.raises(ValueError, match="persist_l1"):
        Controller(fixed=fx)
    with pytest.raises(ValueError, match="persist_until_layer1_change"):
        build(fixed=fx)
