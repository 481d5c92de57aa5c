"""TD learning (9)-(14) reproduces the paper's Fig. 21 in both models."""

from collections import namedtuple

import numpy as np
import pytest

from model import golden, reference
from model.blocks.receptors import turn_value
from model.controller import make_controller
from model.fixed import F_ASE
from model.frame import SensorFrame
from model.params import DEFAULT

Pocket = namedtuple("Pocket", "ase r_prev v_prev")
FORWARD, LEFT, RIGHT = 0, 1, 2
FRONT_FAR = (1.5, 1.5, 1.5, 7, 1)     # dfront >= 0.9 m: r_forward = 1 (12)


def run_sequence(backend, movement, values, frame=FRONT_FAR):
    """ASE after each epoch of one movement, for turn values s_min (13) per epoch."""
    ctrl = make_controller(backend)
    arith = golden.td if backend == "golden" else reference.td
    dtype = np.int64 if backend == "golden" else np.float64
    S = Pocket(np.zeros((1, 3), dtype), np.zeros((1, 3), dtype), np.zeros((1, 3), dtype))
    S.ase[0, movement] = arith.ase_init(ctrl.consts)
    f = ctrl.encode(SensorFrame(*frame))
    arith.start(S, 0, movement, f, values[0], ctrl.consts)
    out = []
    for t, v in enumerate(values[1:], start=1):
        arith.epoch(S, 0, movement, t, f, v, ctrl.consts)
        out.append(float(S.ase[0, movement]) * (2.0 ** -F_ASE if backend == "golden" else 1.0))
    return out


@pytest.mark.parametrize("backend", ["float", "golden"])
def test_forward_100_110_109_9(backend):
    ase = run_sequence(backend, FORWARD, [0, 0, 0, 0])   # values unused for forward
    tol = 1e-9 if backend == "float" else 1e-3   # golden: 2^-16 nA steps
    assert ase[0] == pytest.approx(110.0, abs=tol)
    assert ase[1] == pytest.approx(109.9, abs=tol)
    assert ase[2] == pytest.approx(109.9, abs=tol)       # no error at t = 3


@pytest.mark.parametrize("backend", ["float", "golden"])
def test_right_turn_and_interrupted_left_turn(backend):
    # closest sonar one step off the ideal, then on it: s_min = 6, 7, 7, 6 -> r = s/7 (13)
    right = run_sequence(backend, RIGHT, [6, 7, 7, 6])
    assert right == pytest.approx([114.243, 109.857, 108.429], abs=0.05)
    left = run_sequence(backend, LEFT, [6, 5])           # interrupted after one second
    assert left == pytest.approx([97.2429], abs=0.05)
    assert right[-1] - left[-1] == pytest.approx(11.186, abs=0.05)


@pytest.mark.parametrize("backend", ["float", "golden"])
def test_cut_rules(backend):
    ctrl = make_controller(backend)
    arith = golden.td if backend == "golden" else reference.td
    na = (lambda a: round(a * 2 ** F_ASE)) if backend == "golden" else float
    C = ctrl.consts
    assert not arith.forward_cut(na(109.9), C)           # kept: not weaker than at t = 0
    assert arith.forward_cut(na(99.99), C)
    assert arith.turn_cut(na(97.2429), na(108.429), C) == 1   # the weaker (left) is cut
    assert arith.turn_cut(na(108.429), na(97.2429), C) == 2
    assert arith.turn_cut(na(100.0), na(101.0), C) == 3      # small difference: both cut


@pytest.mark.parametrize("backend", ["float", "golden"])
def test_ase_saturates_at_zero(backend):
    ase = run_sequence(backend, LEFT, [7] + [0] * 3, frame=FRONT_FAR)
    assert min(ase) >= 0.0
    # repeated worst rewards from a low start cannot go negative
    ctrl = make_controller(backend)
    arith = golden.td if backend == "golden" else reference.td
    dtype = np.int64 if backend == "golden" else np.float64
    S = Pocket(np.zeros((1, 3), dtype), np.zeros((1, 3), dtype), np.zeros((1, 3), dtype))
    S.v_prev[0, LEFT] = arith.ase_init(ctrl.consts)      # an absurd expectation: delta << 0
    f = np.zeros(5, dtype)
    arith.epoch(S, 0, LEFT, 1, f, 0, ctrl.consts)
    assert S.ase[0, LEFT] == 0


def test_turn_value_counts_sonars_from_each_regimes_ideal():
    """(13) / Fig. 15, the defaults' ideals: too far one sonar ahead of the side pair, too close
    two behind it, at the target the pair itself. Following on the right the pair is sonars 7
    and 8, 6 and 5 lie toward the front, 9 and 10 toward the back (Fig. 17); on the left the
    pair is 0 and 15, then 1 toward the front and 14, 13 toward the back."""
    lp = DEFAULT.learning
    assert (lp.turn_ideal_toward, lp.turn_ideal_away) == (1, 2)
    right = {s: [turn_value(s, 1, reg, 1, 2) for reg in (-1, 0, 1)] for s in (5, 6, 7, 8, 9, 10)}
    #              too close, target, too far
    assert right == {5: [3, 5, 6], 6: [4, 6, 7], 7: [5, 7, 6], 8: [5, 7, 6], 9: [6, 6, 5],
                     10: [7, 5, 4]}
    left = {s: [turn_value(s, 0, reg, 1, 2) for reg in (-1, 0, 1)] for s in (1, 0, 15, 14, 13)}
    assert left == {1: [4, 6, 7], 0: [5, 7, 6], 15: [5, 7, 6], 14: [6, 6, 5], 13: [7, 5, 4]}
    assert turn_value(3, 1, -1, 1, 2) == 1 and turn_value(0, 1, -1, 1, 2) == 0   # 6 and 9 away
