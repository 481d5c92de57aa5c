"""Bad input gets an error that names the value; distances above 2 m clamp to 2 m."""

import math

import pytest

from model.controller import make_controller
from model.frame import Move, SensorFrame, Side


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -0.01])
@pytest.mark.parametrize("field", ["d_left", "d_front", "d_right"])
def test_bad_distance_is_refused_by_name(field, bad):
    kw = dict(d_left=1.0, d_front=1.0, d_right=1.0, closest_sonar=0, follow="left")
    kw[field] = bad
    with pytest.raises(ValueError, match=field) as e:
        SensorFrame(**kw)
    assert repr(bad) in str(e.value)


def test_non_number_distance():
    with pytest.raises(TypeError, match="d_front"):
        SensorFrame(1.0, "far", 1.0, 0, "left")


@pytest.mark.parametrize("side", ["up", 2, -1, None, True])
def test_unknown_follow_side(side):
    with pytest.raises(ValueError, match=repr(side)):
        SensorFrame(1.0, 1.0, 1.0, 0, side)


@pytest.mark.parametrize("sonar", [-1, 16, 3.0, True])
def test_bad_sonar_index(sonar):
    with pytest.raises(ValueError, match="closest_sonar"):
        SensorFrame(1.0, 1.0, 1.0, sonar, "right")


def test_far_distances_clamp_to_two_metres():
    f = SensorFrame(9.0, 2.5, 1.2, 3, Side.RIGHT)
    assert (f.d_left, f.d_front, f.d_right) == (2.0, 2.0, 1.2)
    assert f.d_side == 1.2
    g = make_controller("golden")
    assert list(g.encode(f)[:3]) == [2000, 2000, 1200]


def test_follow_side_parsing():
    assert SensorFrame(1, 1, 1, 0, "LEFT").follow is Side.LEFT
    assert SensorFrame(1, 1, 1, 0, 1).follow is Side.RIGHT


def test_controller_rejects_bad_arguments():
    with pytest.raises(ValueError, match="backend 'rtl-x'"):
        make_controller("rtl-x")
    with pytest.raises(ValueError, match="seed"):
        make_controller("golden", seed=-3)
    c = make_controller("float")
    with pytest.raises(ValueError, match="n_ticks"):
        c.run(SensorFrame(1, 1, 1, 0, "left"), 0)
    with pytest.raises(TypeError, match="SensorFrame"):
        c.run((1, 1, 1, 0, 0), 1)


def test_move_labels():
    assert (Move.FORWARD | Move.RIGHT).label == "forward+right"
    assert Move.NONE.label == "none"
