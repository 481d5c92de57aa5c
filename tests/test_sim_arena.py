"""Arena files: the shipped ones load; malformed files, unknown names and bad starts are refused."""

import json
import math

import numpy as np
import pytest

from model.frame import Side
from sim.world.arena import ArenaError, known_arenas, load_arena, parse_arena

ROOM = {"walls": [[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0]],
        "start": {"x": 2.0, "y": 1.0, "heading_deg": 90.0}, "follow": "left"}


def _with(**changes) -> dict:
    return {**ROOM, **changes}


def test_shipped_arenas():
    assert {"exp1", "exp2", "exp3"} <= set(known_arenas())
    exp1, exp2, exp3 = (load_arena(n) for n in ("exp1", "exp2", "exp3"))
    assert (exp1.follow, exp2.follow) == (Side.RIGHT, Side.LEFT)
    np.testing.assert_array_equal(exp1.walls.segments, exp2.walls.segments)   # the same room
    assert exp3.name == "exp3" and len(exp3.walls) > len(exp1.walls)


def test_exp1_room_has_the_short_middle_wall_and_room_to_turn_round_it():
    x0, y0, x1, y1 = load_arena("exp1").bounds()
    seg = load_arena("exp1").walls.segments
    inner = seg[(seg[:, 0] > x0) & (seg[:, 0] < x1) & (seg[:, 2] > x0) & (seg[:, 2] < x1)]
    tip = inner[:, [1, 3]].max()
    assert tip < (y1 - y0) / 2 + 1e-9       # considerably shorter than the outer walls
    assert y1 - tip >= 2.5                  # a corridor wide enough for a 1 m wall distance


def test_a_file_of_ones_own(tmp_path):
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(ROOM))
    arena = load_arena(path)
    assert arena.name == "mine" and arena.follow == Side.LEFT
    assert arena.start == pytest.approx((2.0, 1.0, math.pi / 2))
    assert arena.bounds() == (0.0, 0.0, 6.0, 4.0)


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ArenaError, match=r"unknown arena 'exp9'; known arenas: .*exp1.*exp2.*exp3"):
        load_arena("exp9")


def test_missing_file_and_bad_json(tmp_path):
    with pytest.raises(ArenaError, match="does not exist"):
        load_arena(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{walls: ")
    with pytest.raises(ArenaError, match="not valid JSON"):
        load_arena(bad)


@pytest.mark.parametrize("data, message", [
    ([1, 2], "must be a JSON object"),
    (_with(colour="red"), r"unknown key\(s\) \['colour'\]"),
    ({k: v for k, v in ROOM.items() if k != "start"}, r"missing key\(s\) \['start'\]"),
    (_with(walls=[]), "walls must be a non-empty list"),
    (_with(walls=[[0, 0, 1]]), r"wall 0 must be \[x1, y1, x2, y2\]"),
    (_with(walls=[[0, 0, 1, "a"]]), "wall 0 coordinate must be a finite number, not 'a'"),
    (_with(walls=ROOM["walls"] + [[1, 1, 1, 1]]), "wall 4 has zero length"),
    (_with(start={"x": 1, "y": 1}), "start must be an object with keys"),
    (_with(start={"x": 1, "y": 1, "heading_deg": None}), "start heading_deg must be a finite"),
    (_with(follow="up"), "follow side must be 'left' or 'right', not 'up'"),
    (_with(description=3), "description must be a string"),
])
def test_malformed_arenas_are_refused(data, message):
    with pytest.raises(ArenaError, match=message):
        parse_arena(data, name="t", where="t.json")


@pytest.mark.parametrize("start, message", [
    ({"x": 0.1, "y": 2.0, "heading_deg": 0.0}, "overlaps a wall"),       # the tail in the west wall
    ({"x": 3.0, "y": 0.25, "heading_deg": 0.0}, "is 0.038 m from a wall"),  # side 37.5 mm off
    ({"x": 3.0, "y": 0.25, "heading_deg": 90.0}, "overlaps a wall"),       # turned: the tail in it
    ({"x": 8.0, "y": 2.0, "heading_deg": 0.0}, "not enclosed"),            # outside the room
])
def test_bad_start_poses_are_refused(start, message):
    with pytest.raises(ArenaError, match=message):
        parse_arena(_with(start=start), name="t", where="t.json")


def test_a_wall_with_a_gap_is_not_an_enclosure():
    walls = [[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 3, 4], [2, 4, 0, 4], [0, 4, 0, 0]]
    with pytest.raises(ArenaError, match="not enclosed: a ray at"):
        parse_arena(_with(walls=walls, start={"x": 2.5, "y": 2.0, "heading_deg": 0.0}),
                    name="t", where="t.json")


def test_regions_are_validated_and_reported():
    from sim.metrics import region_visit
    base = {"walls": [[0, 0, 4, 0], [4, 0, 4, 4], [4, 4, 0, 4], [0, 4, 0, 0]],
            "start": {"x": 1.0, "y": 1.0, "heading_deg": 0.0}, "follow": "right"}
    with pytest.raises(ArenaError, match="region 'dead end'"):
        parse_arena({**base, "regions": {"dead end": [3, 3, 2, 4]}}, name="t", where="t.json")
    arena = parse_arena({**base, "regions": {"corner": [3, 3, 4, 4]}}, name="t", where="t.json")
    assert arena.regions == {"corner": (3.0, 3.0, 4.0, 4.0)}
    t = np.array([0.0, 0.5, 1.0, 1.5])
    x = np.array([1.0, 3.5, 3.5, 2.0])
    y = np.array([1.0, 3.5, 3.6, 2.0])
    assert region_visit(t, x, y, arena.regions["corner"]) == {
        "entered": True, "escaped": True, "entered_at_step": 1, "visits_s": [[0.5, 1.5]]}
    cut_short = region_visit(t[:3], x[:3], y[:3], arena.regions["corner"])
    assert cut_short["escaped"] is False and cut_short["visits_s"] == [[0.5, None]]
    assert region_visit(t, x * 0, y * 0, arena.regions["corner"]) == {
        "entered": False, "escaped": False, "entered_at_step": None, "visits_s": []}


def test_region_visits_in_and_out_again():
    """Inside from the first sample, out, back in until the end: two visits, the last cut
    short by the run's end."""
    from sim.metrics import region_visit
    t = np.arange(6) * 10.0
    x = np.array([3.5, 3.5, 1.0, 1.0, 3.5, 3.5])
    visit = region_visit(t, x, np.full(6, 3.5), (3.0, 3.0, 4.0, 4.0))
    assert visit["visits_s"] == [[0.0, 20.0], [40.0, None]]
    assert visit["escaped"] is True and visit["entered_at_step"] == 0
