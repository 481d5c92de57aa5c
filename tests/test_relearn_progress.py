"""LearningParams.relearn_progress_m: relearning's count of the time out of the target distance
starts again whenever the distance comes that much nearer the target range (docs/learning.md,
"What to try next"); refused when malformed and by both RTLs."""

from dataclasses import replace

import numpy as np
import pytest

from model import topology as T
from model.blocks import learning
from model.blocks.receptors import turn_regime
from model.controller import golden_constants, initial_state, new_hold
from model.fixed import ONE, derive
from model.params import DEFAULT, LearningParams
from model.state import HOLD_BEST

RELEARN_MS = 100                 # ticks of 1 ms
FOLLOW = 1                       # right: frame[2] is the follow side's distance
J = T.N_L3                       # the right cluster's first layer-4 neuron


def _params(progress_m: float):
    return replace(DEFAULT, learning=replace(DEFAULT.learning, relearn_after_ms=RELEARN_MS,
                                             relearn_progress_m=progress_m))


def _relearned_at(progress_m: float, d_right_mm) -> int | None:
    """The tick at which the completed follow-side winner J is learned again, the right side at
    d_right_mm[t] (the front and the left far): None if it is not."""
    fx = derive(_params(progress_m))
    C = golden_constants(fx)
    S = initial_state(np.int64, ONE, 0, away_first=bool(fx.away_first))
    H = new_hold(fx)
    S.complete[J] = 1
    S.active[T.C_L4[FOLLOW]] = T.L4_BASE[0] + J
    for t, d in enumerate(d_right_mm):
        frame = np.array([2000, 2000, int(d), 8, FOLLOW], np.int64)
        learning._track_winners.py_func(S, H, C, FOLLOW, turn_regime(frame, C), frame)
        if not S.complete[J]:
            return t
    return None


def test_a_robot_coming_back_is_not_relearned_one_standing_off_is():
    coming_back = 1800 - np.arange(300)          # 1 mm nearer the far bound (1.1 m) a tick
    # off: the count reaches 100 on the 100th tick out of the target distance
    assert _relearned_at(0.0, coming_back) == RELEARN_MS - 1
    # 50 mm: every 51 mm nearer than the best since the count began, the count starts again
    # (at most 51 ticks), so the winner bringing the robot in is kept
    assert _relearned_at(0.05, coming_back) is None
    # standing 1.8 m off, or drifting out: no progress, relearned as without the variant
    assert _relearned_at(0.05, np.full(300, 1800)) == RELEARN_MS - 1
    assert _relearned_at(0.05, 1300 + np.arange(300)) == RELEARN_MS - 1
    # progress smaller than 50 mm in 100 ticks does not restart the count
    assert _relearned_at(0.05, 1800 - np.arange(300) // 3) == RELEARN_MS - 1


def test_the_best_distance_has_its_own_slot_of_the_state():
    assert len(new_hold(derive(_params(0.0)))) == 7
    hold = new_hold(derive(_params(0.05)))
    # after the 7 slots of every variant and the motor persistence's 5
    assert len(hold) == 13 and HOLD_BEST == 12 and hold[HOLD_BEST] == 0


@pytest.mark.parametrize("bad", [-0.01, 2.5, True, "0.05", float("nan")])
def test_bad_values_are_refused_naming_them(bad):
    with pytest.raises(ValueError, match=f"relearn_progress_m must be 0 .* not {bad!r}"):
        LearningParams(relearn_progress_m=bad)


def test_both_rtls_refuse_it():
    from hdl.controller import Controller
    from hdl.seq.program import build
    fx = derive(_params(0.05))
    with pytest.raises(ValueError, match="relearn_progress_mm = 50"):
        Controller(fixed=fx)
    with pytest.raises(ValueError, match="relearn_progress_m"):
        build(fixed=fx)
