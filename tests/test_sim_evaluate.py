"""sim.research.evaluate: parameter overrides, and the experiment sequence at several seeds."""

import json

import pytest

from model.controller import make_controller
from model.params import DEFAULT, paper_protocol
from sim.backends.oracle import make_oracle
from sim.loop import run_experiment
from sim.research.evaluate import evaluate, kept_regions, main, override


def test_override_changes_one_field():
    p = override(DEFAULT, "activity.decay_shift=7")
    assert p.activity.decay_shift == 7 and p.activity.hysteresis == DEFAULT.activity.hysteresis
    assert override(DEFAULT, "learning.regime_from_start=false").learning.regime_from_start is False
    assert override(DEFAULT, "synapse.layer4.ase_na=2.5").synapse("layer4").ase_na == 2.5
    assert override(paper_protocol(), "activity.hysteresis=1024").activity.hysteresis == 1024
    assert DEFAULT.activity.decay_shift == 8          # the defaults are not touched


@pytest.mark.parametrize("assignment, message", [
    ("activity.decay_shift", "expected section.field=value"),
    ("=7", "expected section.field=value"),
    ("activity.decay_shift=seven", "'seven' is not JSON"),
    ("optics.gain=1", "'optics.gain' does not name a parameter"),
    ("activity=1", "'activity' does not name a parameter"),
    ("activity.nope=1", "has no field 'nope'"),
    ("synapse.layer9.ase_na=1", "unknown synapse class 'layer9'"),
    ("synapse.layer4.gain=1", "has no field 'gain'"),
    ("synapse.layer4=1", "expected synapse.<class>.<field>"),
    ("activity.decay_shift=99", "decay_shift must be 1-16, not 99"),   # the class's own check
])
def test_override_refuses_what_is_not_a_parameter(assignment, message):
    with pytest.raises(ValueError, match=message):
        override(DEFAULT, assignment)


def test_evaluate_runs_the_sequence_per_seed(tmp_path):
    p = override(DEFAULT, "activity.decay_shift=8")
    results = evaluate(p, seeds=[1], duration_s=8.0, jobs=1, out=tmp_path, progress=False)
    assert list(results) == [1] and list(results[1]) == ["exp1", "exp2", "exp3"]
    alone = run_experiment("exp1", make_controller("golden", seed=1, params=p),
                           duration_s=8.0, seed=1).summary()
    for key in ("in_band_fraction_last_500s", "collisions", "layer_counts"):
        assert results[1]["exp1"][key] == alone[key]
    assert (tmp_path / "seed1" / "exp3-golden" / "summary.json").exists()
    with pytest.raises(ValueError, match="seeds"):
        evaluate(p, seeds=[1, 1], out=tmp_path)
    with pytest.raises(ValueError, match="jobs"):
        evaluate(p, seeds=[1], jobs=0, out=tmp_path)


def test_reuse_reads_only_runs_of_the_same_setting(tmp_path):
    """``reuse`` reads a seed's runs back only when they ran under the same parameters, duration,
    limiter and backend; a changed default or duration runs the seed again."""
    first = evaluate(DEFAULT, seeds=[0], duration_s=3.0, jobs=1, out=tmp_path, progress=False)
    marker = tmp_path / "seed0" / "exp1-golden" / "summary.json"
    stored = json.loads(marker.read_text())
    marker.write_text(json.dumps(dict(stored, collisions=-1)))   # so that a read is told apart
    again = evaluate(DEFAULT, seeds=[0], duration_s=3.0, jobs=1, out=tmp_path, progress=False,
                     reuse=True)
    assert again[0]["exp1"]["collisions"] == -1 and again[0]["exp2"] == first[0]["exp2"]
    changed = override(DEFAULT, "learning.forward_stop_m=0.5")
    for params, duration, limiter in ((changed, 3.0, True), (DEFAULT, 2.0, True),
                                      (DEFAULT, 3.0, False)):
        marker.write_text(json.dumps(dict(stored, collisions=-1)))
        rerun = evaluate(params, seeds=[0], duration_s=duration, jobs=1, out=tmp_path,
                         progress=False, reuse=True, limiter=limiter)
        assert rerun[0]["exp1"]["collisions"] == 0
    evaluate(DEFAULT, seeds=[0], duration_s=3.0, jobs=1, out=tmp_path, progress=False)
    older = {k: v for k, v in stored.items() if k != "out_of_band_last_500s"}
    marker.write_text(json.dumps(dict(older, collisions=-1)))    # a summary from before the split
    rerun = evaluate(DEFAULT, seeds=[0], duration_s=3.0, jobs=1, out=tmp_path, progress=False,
                     reuse=True)
    assert rerun[0]["exp1"]["collisions"] == 0 and "out_of_band_last_500s" in rerun[0]["exp1"]


def test_evaluate_drives_the_robot_at_the_given_speeds(tmp_path):
    results = evaluate(DEFAULT, seeds=[0], duration_s=6.0, forward_speed=0.2, turn_rate=0.3,
                       jobs=1, out=tmp_path, progress=False)
    alone = run_experiment("exp3", make_controller("golden", seed=0), duration_s=6.0, seed=0,
                           forward_speed=0.2, turn_rate=0.3).summary()
    assert results[0]["exp3"]["path_length_m"] == alone["path_length_m"]
    assert results[0]["exp3"]["forward_speed_m_s"] == 0.2
    assert results[0]["exp3"]["turn_rate_rad_s"] == 0.3


def test_cli_prints_and_writes_the_figures(tmp_path, capsys):
    assert main(["--set", "learning.start_hold_ms=0", "--seeds", "2", "--duration", "5",
                 "--jobs", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "learning.start_hold_ms=0" in out and "mean in band" in out
    fig = json.loads((tmp_path / "learning.start_hold_ms=0" / "evaluate.json").read_text())
    assert fig["sets"] == ["learning.start_hold_ms=0"] and len(fig["runs"]) == 3
    assert fig["regions"] == 2          # exp3's two cul-de-sacs
    assert (tmp_path / "learning.start_hold_ms=0" / "timeline.png").stat().st_size > 0
    assert main(["--forward-speed", "0.2", "--turn-rate", "0.3", "--seeds", "2", "--duration",
                 "2", "--jobs", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    fig = json.loads((tmp_path / "speeds0.2_0.3" / "evaluate.json").read_text())
    assert (fig["forward_speed_m_s"], fig["turn_rate_rad_s"]) == (0.2, 0.3)
    assert fig["limiter"] is True
    assert main(["--no-limiter", "--seeds", "2", "--duration", "2", "--jobs", "1", "--out",
                 str(tmp_path), "--no-progress"]) == 0
    fig = json.loads((tmp_path / "nolimiter" / "evaluate.json").read_text())
    assert fig["limiter"] is False and fig["vetoed_steps"] == 0
    assert all(r["vetoed_steps"] == 0 for r in fig["runs"])


def test_kept_regions_names_a_visit_cut_short_beside_the_ones_that_ended():
    def run(seed, visits, escaped):
        return {"arena": "exp3", "seed": seed, "model_seconds": 1500.0, "escaped": escaped,
                "visits_s": visits}
    runs = [run(0, {"west": [[900.0, 1130.0]], "east": [[600.0, 789.5]]}, ["west", "east"]),
            run(1, {"west": [[1325.0, None]], "east": [[500.0, 844.0]]}, ["east"]),
            run(2, {"west": [], "east": None}, [])]       # not entered; a summary without visits
    assert kept_regions(runs) == ("exp3 seed 1 west (entered at 1325 s, inside for the last 175 s)"
                                  "; the visits that ended lasted 190-344 s")
    assert kept_regions(runs[:1]) == ""


def test_cli_refuses_a_bad_assignment_naming_it(capsys):
    with pytest.raises(SystemExit):
        main(["--set", "activity.nope=1", "--no-progress"])
    assert "has no field 'nope'" in capsys.readouterr().err


def test_evaluate_runs_a_reference_as_the_loop_alone_runs_it(tmp_path):
    """A rule-based reference (`sim.backends.oracle`) goes through the same sequence; exp1's
    figures are those of the reference run on its own, and each run's files are named after it."""
    results = evaluate(DEFAULT, seeds=[3], duration_s=6.0, jobs=1, out=tmp_path, progress=False,
                       backend="oracle-l4", limiter=False)
    alone = run_experiment("exp1", make_oracle("oracle-l4", seed=3), duration_s=6.0, seed=3,
                           limiter=False).summary()
    for key in ("in_band_fraction", "path_length_m", "collisions", "layer_counts"):
        assert results[3]["exp1"][key] == alone[key]
    assert (tmp_path / "seed3" / "exp2-oracle-l4" / "summary.json").exists()
    assert not (tmp_path / "seed3" / "exp2-golden").exists()
    with pytest.raises(ValueError, match="backend must be one of .*not 'rtl'"):
        evaluate(DEFAULT, seeds=[3], out=tmp_path, backend="rtl")


def test_cli_backend_names_the_folder_and_the_report(tmp_path, capsys):
    assert main(["--backend", "oracle", "--no-limiter", "--seeds", "4", "--duration", "3",
                 "--jobs", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "oracle_nolimiter: oracle, 3 s per run" in capsys.readouterr().out
    fig = json.loads((tmp_path / "oracle_nolimiter" / "evaluate.json").read_text())
    assert fig["backend"] == "oracle" and len(fig["runs"]) == 3
    with pytest.raises(SystemExit):
        main(["--backend", "board", "--no-progress"])
    assert "invalid choice: 'board'" in capsys.readouterr().err
