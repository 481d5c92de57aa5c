"""The protocol variants of LearningParams / ActivityParams (docs/learning.md): refused when
malformed, and each doing what its comment says, in both models."""

from collections import namedtuple
from dataclasses import replace

import numpy as np
import pytest

from model import topology as T
from model.blocks.activity import find_active
from model.controller import make_controller
from model.params import DEFAULT, ActivityParams, LearningParams

from test_protocol import STILL


@pytest.mark.parametrize("field, bad", [("start_hold_ms", -1), ("turn_epoch_ms", 1.5),
                                        ("relearn_after_ms", 70000), ("start_hold_ms", True),
                                        ("turn_ideal_away", 8), ("turn_ideal_toward", -1),
                                        ("turn_ideal_away", 1.0), ("turn_ideal_toward", True)])
def test_bad_variant_values_are_refused(field, bad):
    with pytest.raises(ValueError, match=field):
        LearningParams(**{field: bad})


def test_bad_hysteresis_is_refused():
    with pytest.raises(ValueError, match="hysteresis"):
        ActivityParams(hysteresis=-1)


def _active(act, active, h):
    C = namedtuple("C", "act_hysteresis")(h)
    find_active(active, np.ones(T.N_NEURONS, np.int64), act, C)
    return active


def test_hysteresis_keeps_the_incumbent_until_clearly_beaten():
    base = T.CLUSTER_BASE[0]
    act = np.zeros(T.N_NEURONS, np.int64)
    act[base], act[base + 1] = 100, 120
    active = np.full(T.N_CLUSTERS, -1, np.int64)
    assert _active(act, active, 50)[0] == base + 1      # no incumbent: the argmax
    act[base] = 169
    assert _active(act, active, 50)[0] == base + 1      # beaten by 49 < 50: kept
    act[base] = 170
    assert _active(act, active, 50)[0] == base          # beaten by 50: replaced
    act[base + 1] = 170
    assert _active(act, active, 0)[0] == base           # h = 0: argmax, lowest index on a tie
    active[0] = base + 1
    assert _active(act, active, 0)[0] == base


@pytest.mark.parametrize("backend", ["float", "golden"])
def test_turn_epoch_length(backend):
    p = replace(DEFAULT, learning=replace(DEFAULT.learning, turn_epoch_ms=1500))
    ctrl = make_controller(backend, seed=3, params=p)
    ctrl.run_trace(STILL, 40_000)
    gaps = {"forward": set(), "turn": set()}
    log = ctrl.stats()["ase_log"]
    for a, b in zip(log, log[1:]):
        if (a["cluster"], a["index"], a["movement"]) == (b["cluster"], b["index"], b["movement"]) \
                and b["epoch"] == a["epoch"] + 1:
            gaps["forward" if a["movement"] == "forward" else "turn"].add(b["tick"] - a["tick"])
    assert min(gaps["turn"]) == 1500                    # uninterrupted; resumed ones later
    assert not gaps["forward"] or min(gaps["forward"]) == DEFAULT.learning.epoch_ms
