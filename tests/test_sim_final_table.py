"""sim.research.final_table: a learned run's table driven without learning, and its refusals."""

import json

import pytest

from model.frame import Move, SensorFrame, Side
from sim.backends.oracle import PerceivedOracle, make_oracle
from sim.loop import run_experiment
from sim.research import evaluate, final_table
from sim.research.departures import noisy_sensors
from sim.world.laser import FRONT_OFFSET_M
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S


def _summary(follow, learned):
    return {"follow": follow, "learned": learned}


def test_table_of_keeps_the_completed_neurons_of_the_follow_side():
    s = _summary("right", [
        {"cluster": "right", "situation": "IEH", "move": "forward+left", "complete": True},
        {"cluster": "right", "situation": "JEG", "move": "none", "complete": False},
        {"cluster": "left", "situation": "IEC", "move": "forward", "complete": True},
        {"cluster": "right", "situation": "?", "move": "left", "complete": True},
    ])
    assert final_table.table_of(s) == {"IEH": Move.FORWARD | Move.LEFT}


def test_a_table_entry_replaces_the_wanted_movement(monkeypatch):
    o = PerceivedOracle(layer=4, table={"IEH": Move.FORWARD | Move.LEFT})
    frame = SensorFrame(2.0, 2.0, 1.5, 5, Side.RIGHT)
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: "IEH")
    assert o.run(frame, 1) == Move.FORWARD | Move.LEFT
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: "JEH")
    assert o.run(frame, 1) == Move.FORWARD | Move.RIGHT      # not in the table: the wanted one


def test_a_cell_with_no_movement_continues_the_command_before_it(monkeypatch):
    # a learned neuron with every connection cut sends layer 5 no spike: the latched movement
    # goes on, and the robot does not stand still
    o = PerceivedOracle(layer=4, table={"KDG": Move.NONE})
    frame = SensorFrame(2.0, 0.5, 1.0, 3, Side.RIGHT)
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: None)
    assert o.run(frame, 1) == Move.FORWARD                   # no winner: forward
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: "KDG")
    assert o.run(frame, 1) == Move.FORWARD
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: "JEH")
    assert o.run(frame, 1) == Move.FORWARD | Move.RIGHT
    monkeypatch.setattr(o.seen, "of_layer", lambda layer, follow: "KDG")
    assert o.run(frame, 1) == Move.FORWARD | Move.RIGHT
    assert o.run(frame, 1) == Move.FORWARD | Move.RIGHT


@pytest.mark.parametrize("table, error, message", [
    ({"IEX": Move.FORWARD}, ValueError, "'IEX'"),
    ({"IEH": "forward"}, TypeError, "table\\['IEH'\\]"),
])
def test_a_bad_table_is_refused_naming_it(table, error, message):
    with pytest.raises(error, match=message):
        PerceivedOracle(layer=4, table=table)


def test_with_no_completed_neuron_it_is_the_layer4_reference(tmp_path, capsys):
    # 4 s: no neuron completes its three movements, so the table is empty and the run must be
    # the oracle-l4 reference's, evaluated on its own
    for backend in ("golden", "oracle-l4"):
        assert evaluate.main(["--backend", backend, "--no-limiter", "--seeds", "1", "--duration",
                              "4", "--jobs", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    assert final_table.main([str(tmp_path / "nolimiter"), "--jobs", "1"]) == 0
    rows = json.loads((tmp_path / "nolimiter" / "final_table.json").read_text())["runs"]
    ref = {(r["seed"], r["arena"]): r for r in json.loads(
        (tmp_path / "oracle-l4_nolimiter" / "evaluate.json").read_text())["runs"]}
    assert [(r["seed"], r["arena"]) for r in rows] == [(1, "exp1"), (1, "exp2")]
    for r in rows:
        assert r["table_in_band_last_500s"] == ref[(1, r["arena"])]["in_band_last_500s"]
        assert r["table_collisions"] == ref[(1, r["arena"])]["collisions"]
    assert "exp1: runs at 95% or more" in capsys.readouterr().out


def test_refusals_are_one_line_with_status_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        final_table.main([str(tmp_path)])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "evaluate.json" in err[0]
    (tmp_path / "evaluate.json").write_text(json.dumps({"backend": "oracle", "runs": []}))
    with pytest.raises(SystemExit) as e:
        final_table.main([str(tmp_path)])
    assert e.value.code == 2 and "'oracle'" in capsys.readouterr().err


def test_cells_replaces_one_differing_cell_at_a_time(tmp_path, monkeypatch):
    # a table with one cell off the wanted one (JEG learned forward+left, wanted forward): put
    # back, the table is the wanted one, so the run is the oracle-l4 reference's
    evaluation = {"backend": "golden", "paper_protocol": False, "protocol": "defaults",
                  "restored": [], "sets": [], "noise_scale": 1.0, "front_offset_m": FRONT_OFFSET_M,
                  "duration_s": 3.0, "forward_speed_m_s": FORWARD_SPEED_M_S,
                  "turn_rate_rad_s": TURN_RATE_RAD_S}
    learned = {"exp1": _summary("right", [{"cluster": "right", "situation": "JEG",
                                           "move": "forward+left", "complete": True}]),
               "exp2": _summary("left", [])}
    for arena, s in learned.items():
        d = tmp_path / "seed0" / f"{arena}-golden"
        d.mkdir(parents=True)
        d.joinpath("summary.json").write_text(json.dumps(
            {**s, "in_band_fraction_last_500s": 0.5, "collisions": 0}))
    monkeypatch.setattr(final_table, "TARGET", 1.01)       # every run below it
    rows, swaps = final_table._run_seed(tmp_path, evaluation, 0, True)
    assert [(c["arena"], c["situation"], c["learned"], c["wanted"]) for c in swaps] == [
        ("exp1", "JEG", "forward+left", "forward")]
    ref = run_experiment("exp1", make_oracle("oracle-l4", seed=0), duration_s=3.0, seed=0,
                         sensors=noisy_sensors(front_offset_m=FRONT_OFFSET_M),
                         limiter=False).summary()
    assert swaps[0]["in_band_last_500s"] == ref["in_band_fraction_last_500s"]
    assert rows[0]["table_in_band_last_500s"] == swaps[0]["table_in_band_last_500s"]
