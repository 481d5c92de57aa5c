"""LearningParams.regime_from_layer1: a movement starts scored against the regime its layer-1
situation names, restated here from the paper's letters (D near front; A/F near, C/H far side),
and not the distances'. Both models run the shared protocol block."""

import random
from dataclasses import replace

import pytest

from model import topology as T
from model.blocks.learning import HOLD_REGIME
from model.blocks.receptors import turn_regime
from model.controller import make_controller
from model.frame import SensorFrame, Side
from model.params import DEFAULT

# 200-ms epochs and a 100-ms hold, so that many movements start within a short stream
PARAMS = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=200, start_hold_ms=100,
                                           regime_from_layer1=True))


def frames(seed: int, n: int):
    """n frames: side and front distances around the regime bounds, held 0.5-2 s each."""
    rng = random.Random(seed)
    while n > 0:
        side = rng.uniform(0.6, 1.4)
        frame = SensorFrame(d_left=2.0, d_front=rng.uniform(0.5, 2.0), d_right=side,
                            closest_sonar=rng.choice((6, 7, 8, 9)), follow=Side.RIGHT)
        hold = min(n, rng.randrange(500, 2000))
        yield frame, hold
        n -= hold


def named_regime(active, follow: int, distance_regime: int) -> int:
    """The regime of the active layer-1 front and follow-side neurons, by their letters."""
    front = T.L1_NAMES[active[T.C_FRONT]] if active[T.C_FRONT] >= 0 else None
    n = active[T.L1_CLUSTERS[1 + follow]]
    if front == "D":
        return -1
    if n < 0:
        return distance_regime
    near, target, far = T.SIDE_LETTERS[follow]
    return {near: -1, target: 0, far: 1}[T.L1_NAMES[n]]


@pytest.mark.parametrize("backend", ["golden", "float"])
def test_movements_start_on_the_layer1_regime(backend):
    c = make_controller(backend, params=PARAMS, seed=0)
    starts = differ = 0
    for frame, hold in frames(seed=3, n=60_000):
        for _ in range(hold):
            running = c.state.ep[0]
            c.tick(frame)
            if not running and c.state.ep[0]:
                starts += 1
                by_distance = turn_regime(c.encode(frame), c.consts)
                want = named_regime(c.state.active, int(frame.follow), by_distance)
                assert c.hold[HOLD_REGIME] == want, (c.ticks, c.state.active[:4], frame)
                differ += want != by_distance
    assert starts >= 10 and differ >= 3, (starts, differ)


def test_off_by_default_and_in_the_paper_protocol():
    from model.params import paper_protocol
    assert DEFAULT.learning.regime_from_layer1 is False
    assert paper_protocol(PARAMS).learning.regime_from_layer1 is False
