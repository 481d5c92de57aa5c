"""The rule-based references (sim.backends.oracle): the wanted movement of every situation, and a
run."""

from dataclasses import replace

import pytest

from model.frame import Move, SensorFrame, Side
from model.params import DEFAULT
from sim.backends.oracle import PerceivedOracle, SituationOracle
from sim.loop import controller_for, run_experiment

F, L, R = Move.FORWARD, Move.LEFT, Move.RIGHT
# docs/learning.md, right-wall following: (closest sonar, d_front, d_right) -> wanted movement.
# Sonar 7 is the right side pair (alongside, J), 5 two toward the front (facing, I), 10 toward
# the back (facing away, K).
RIGHT_CASES = [
    (7, 2.0, 0.7, F | L), (5, 2.0, 0.7, F | L), (10, 2.0, 0.7, F),       # too close: JEF IEF KEF
    (7, 2.0, 1.0, F), (5, 2.0, 1.0, F | L), (10, 2.0, 1.0, F | R),       # target: JEG IEG KEG
    (7, 2.0, 1.5, F | R), (5, 2.0, 1.5, F), (10, 2.0, 1.5, F | R),       # too far: JEH IEH KEH
    (7, 0.5, 1.0, L), (5, 0.5, 0.7, L), (10, 0.5, 1.5, L),               # front near: the turn away
]


@pytest.mark.parametrize("sonar, front, right, want", RIGHT_CASES)
def test_situation_oracle_right_wall(sonar, front, right, want):
    frame = SensorFrame(2.0, front, right, sonar, Side.RIGHT)
    assert SituationOracle().run(frame, 10) == want


def test_situation_oracle_mirrors_for_the_left_wall():
    # sonar 0 is the left side pair, 2 toward the front; too close alongside: forward + right
    assert SituationOracle().run(SensorFrame(0.7, 2.0, 2.0, 0, Side.LEFT), 1) == F | R
    assert SituationOracle().run(SensorFrame(1.5, 2.0, 2.0, 0, Side.LEFT), 1) == F | L
    assert SituationOracle().run(SensorFrame(1.0, 0.5, 2.0, 2, Side.LEFT), 1) == R


@pytest.mark.parametrize("near, far", [(DEFAULT.learning.turn_near_m, DEFAULT.learning.turn_far_m),
                                       (0.9, 1.1)])   # the defaults', and the paper's
def test_boundaries_are_the_turn_regimes(near, far):
    params = replace(DEFAULT, learning=replace(DEFAULT.learning, turn_near_m=near, turn_far_m=far))
    o = SituationOracle(params=params)
    at = lambda d: o.situation(SensorFrame(2.0, 2.0, d, 7, Side.RIGHT))[2]  # noqa: E731
    assert (at(near - 0.001), at(near), at(far), at(far + 0.001)) == (0, 1, 1, 2)


def test_oracles_drive_a_short_run_without_collision():
    for backend in ("oracle", "oracle-snn", "oracle-l2", "oracle-l3", "oracle-l4"):
        c = controller_for(backend, seed=0)
        assert isinstance(c, (SituationOracle, PerceivedOracle))
        r = run_experiment("exp1", c, duration_s=20, seed=0)
        assert r.collisions == 0
        assert r.summary()["in_band_fraction"] > 0.5
        assert r.backend == backend


def test_perceived_oracle_refuses_other_layers():
    for layer in (0, 5):
        with pytest.raises(ValueError, match=f"layer must be 1, 2, 3 or 4, not {layer}"):
            PerceivedOracle(layer=layer)


def test_the_layer_2_reference_takes_its_orientation_from_layer_1():
    # right-wall following, the wall 1.0 m to the side, its closest sonar 10 (facing away: K):
    # once grown, layer 2 names the front far and the side at the target (EG) and layer 1 the
    # orientation K, so the reference drives KEG's wanted movement, forward with the turn right
    o = PerceivedOracle(layer=2)
    frame = SensorFrame(2.0, 2.0, 1.0, 10, Side.RIGHT)
    for _ in range(1000):
        move = o.run(frame, 10)
    assert o.seen.of_layer(2, Side.RIGHT) == "EG" and o.seen.of_layer(1, Side.RIGHT) == "KEG"
    assert move == F | R


def test_unknown_backend_names_the_known_ones():
    with pytest.raises(ValueError, match="'neural'.*oracle-snn"):
        controller_for("neural", seed=0)
