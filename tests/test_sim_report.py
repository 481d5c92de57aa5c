"""sim.research.report and the files of make evaluate, ablate, noise and search, from hand-made run
results (every expected figure below is worked out by hand from the inputs)."""

import json

import pytest

import sim.research.evaluate as ev
from sim.research.ablate import markdown as ablate_markdown
from sim.research.noise_sweep import markdown as noise_markdown
from sim.research.report import report, run_rows, split_of, table
from sim.research.search import (SPACE, _check_defaults, assignments, continued_sampler,
                                 measured_before, objective_value)


def _summary(band, collisions=0, vetoed=0, regions=None, all_round=None, stay=30.0):
    return {"model_seconds": 1500.0, "in_band_fraction_last_500s": band, "collisions": collisions,
            "longest_stay_last_500s_s": stay,
            "in_band_fraction_last_500s_all_round": band if all_round is None else all_round,
            "out_of_band_last_500s": {"near": 0.0, "far": round(1.0 - band, 2), "lost": 0.0},
            "limiter": {"vetoed_steps": vetoed, "vetoed_steps_last_500s": vetoed // 2},
            "regions": {k: {"escaped": v, "entered": True} for k, v in (regions or {}).items()},
            "learned_as_wanted": {"as_wanted": 1, "completed": 2}}


# seeds 0, 1 tune; 5, 6, 7 validate; 12 is held out
RESULTS = {
    0: {"exp1": _summary(0.96), "exp3": _summary(0.90, regions={"A": True, "B": True})},
    1: {"exp1": _summary(0.80, 2, 10, all_round=0.97), "exp3": _summary(0.70, regions={"A": True, "B": False})},
    5: {"exp1": _summary(0.95), "exp3": _summary(0.99, regions={"A": False, "B": False})},
    6: {"exp1": _summary(0.99, stay=300.0), "exp3": _summary(0.60, 1, regions={"A": True, "B": True})},
    7: {"exp1": _summary(0.50, 7, 100, all_round=0.96), "exp3": _summary(0.97, regions={"A": True, "B": True})},
    12: {"exp1": _summary(0.20), "exp3": _summary(0.10, regions={"A": False, "B": True})},
}


def test_splits():
    assert [split_of(s) for s in (0, 4, 5, 9, 10, 12)] == \
        ["tuning", "tuning", "validation", "validation", "held-out", "held-out"]


def test_report_figures_by_hand():
    rep = report(run_rows(RESULTS))
    e1, e3 = rep["experiments"]["exp1"], rep["experiments"]["exp3"]
    assert list(e1) == ["all", "tuning", "validation", "held-out"]
    # exp1, all: 0.20 0.50 0.80 0.95 0.96 0.99 -> median (0.80 + 0.95) / 2
    assert e1["all"]["median_in_band"] == pytest.approx(0.875)
    assert (e1["all"]["worst_in_band"], e1["all"]["worst_seed"]) == (0.20, 12)
    assert e1["all"]["at_or_above_target"] == 3           # 0.95 counts
    assert (e1["all"]["collisions"], e1["all"]["runs_with_collisions"]) == (9, 2)
    assert e1["all"]["vetoed_steps"] == 110
    assert e1["tuning"]["median_in_band"] == pytest.approx(0.88)
    assert (e1["tuning"]["worst_in_band"], e1["tuning"]["worst_seed"]) == (0.80, 1)
    assert (e1["tuning"]["at_or_above_target"], e1["tuning"]["runs"]) == (1, 2)
    assert e1["validation"]["median_in_band"] == 0.95
    assert (e1["validation"]["worst_in_band"], e1["validation"]["worst_seed"]) == (0.50, 7)
    assert e1["validation"]["at_or_above_target"] == 2
    assert (e1["validation"]["collisions"], e1["validation"]["runs_with_collisions"]) == (7, 1)
    assert e1["held-out"]["seeds"] == [12]
    # all round: exp1 0.96, 0.97 (tuning), 0.95, 0.99, 0.96 (validation), 0.20 (held out)
    assert e1["tuning"]["median_in_band_all_round"] == pytest.approx(0.965)
    assert (e1["tuning"]["at_or_above_target_all_round"],
            e1["validation"]["at_or_above_target_all_round"],
            e1["all"]["at_or_above_target_all_round"]) == (2, 3, 5)
    assert e1["validation"]["median_in_band_all_round"] == 0.96
    # without a stall (120 s or more in one place): seed 6's 0.99 stayed 300 s
    assert (e1["validation"]["at_or_above_target_no_stall"],
            e1["all"]["at_or_above_target_no_stall"]) == (1, 2)
    # exp3: left 2 + 1 + 0 + 2 + 2 + 1 of 12; all left in 3 runs (seeds 0, 6, 7)
    assert (e3["all"]["escaped"], e3["all"]["regions"], e3["all"]["runs_all_escaped"]) == \
        (8, 12, 3)
    assert (e3["validation"]["escaped"], e3["validation"]["regions"]) == (4, 6)
    assert e3["validation"]["median_in_band"] == 0.97
    assert e3["validation"]["at_or_above_target"] == 2
    assert e3["tuning"]["at_or_above_target"] == 0
    runs = {(r["seed"], r["arena"]): r for r in rep["runs"]}
    assert runs[(1, "exp3")]["escaped"] == ["A"] and runs[(7, "exp1")]["split"] == "validation"
    lines = table(rep).splitlines()
    assert ("| exp1 | validation (5-7) | 95.0% | 50.0% (7) | 2 of 3 | 7 (1) | - | 3 of 3 | "
            "1 of 3 |") in lines
    assert ("| exp3 | tuning (0,1) | 80.0% | 70.0% (1) | 0 of 2 | 0 (0) | 3 of 4 | 0 of 2 | "
            "0 of 2 |") in lines
    for by_split in rep["experiments"].values():         # a report written before "all round"
        for f in by_split.values():
            del f["at_or_above_target_all_round"]
    assert "| exp3 | tuning (0,1) | 80.0% | 70.0% (1) | 0 of 2 | 0 (0) | 3 of 4 | - | 0 of 2 |" \
        in table(rep).splitlines()
    old = _summary(0.99)
    del old["longest_stay_last_500s_s"]                  # a run stored without the stay
    f = report(run_rows({5: {"exp1": old}, 6: {"exp1": _summary(0.99)}}))["experiments"]["exp1"]
    assert f["all"]["at_or_above_target_no_stall"] is None and f["validation"]["runs"] == 2


def test_evaluate_writes_report_json_and_the_plot(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(ev, "evaluate_setting", lambda setting, **kw: RESULTS)
    assert ev.main(["--seeds", "0,1,5,6,7,12", "--no-limiter", "--out", str(tmp_path),
                    "--no-progress"]) == 0
    out = tmp_path / "nolimiter"
    rep = json.loads((out / "report.json").read_text())
    assert rep["experiments"]["exp1"]["validation"]["worst_in_band"] == 0.50
    assert rep["experiments"]["exp1"]["validation"]["at_or_above_target"] == 2
    assert (out / "in_band.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = json.loads((out / "evaluate.json").read_text())      # the old figures stay
    assert fig["collisions"] == 10 and fig["escaped"] == 8 and fig["limiter"] is False
    assert fig["mean_in_band_last_500s"] == pytest.approx(
        (0.96 + 0.80 + 0.95 + 0.99 + 0.50 + 0.20 + 0.90 + 0.70 + 0.99 + 0.60 + 0.97 + 0.10) / 12)
    printed = capsys.readouterr().out
    assert "| exp1 | validation (5-7) | 95.0% |" in printed
    # 1 - the mean in band above: (12 - 8.66) / 12, all of it farther
    assert ("out of band over the last 500 s (means): 0.0% nearer, 27.8% farther, 0.0% with the "
            "wall lost") in printed


def test_ablation_and_noise_tables():
    base = report(run_rows({5: {"exp1": _summary(0.90), "exp2": _summary(0.80),
                                "exp3": _summary(0.70, regions={"A": True, "B": False})}}))
    hyst = report(run_rows({5: {"exp1": _summary(0.95, 3), "exp2": _summary(0.60),
                                "exp3": _summary(0.70, regions={"A": True, "B": True})}}))
    text = ablate_markdown({"defaults": base, "hysteresis": hyst}, seeds=[5], duration_s=1500)
    row = next(ln for ln in text.splitlines() if ln.startswith("| hysteresis |"))
    assert row.endswith("| 95.0% / 95.0% (+5.0), 3 coll. | 60.0% / 60.0% (-20.0), 0 coll. | "
                        "70.0% / 70.0% (+0.0), 0 coll., 2/2 left |")
    assert "| epoch |" in text and "not measured" in text
    text = noise_markdown({0.0: base, 3.0: hyst}, seeds=[5], duration_s=1500)
    assert "| 3x | 95.0% / 95.0%, 1 of 1 >= 95 %, 3 coll. |" in text


def test_search_space_and_objective():
    _check_defaults()                                   # each value list starts at the default
    sets, front = assignments({k: v[0] for k, v in SPACE.items()})
    assert "learning.turn_near_m=0.9" in sets and "learning.turn_far_m=1.1" in sets
    assert "learning.forward_stop_m=0.7" in sets and "learning.epoch_ms=4000" in sets
    assert front == pytest.approx(0.3)
    choice = {k: v[-1] for k, v in SPACE.items()}      # ISI 159: the class bounds 5 cm out
    sets, front = assignments(choice)
    assert "receptors.isi_at_zero_ms=159.0" in sets and "learning.turn_near_m=0.95" in sets
    assert "learning.turn_from_start=false" in sets and "learning.forward_stop_m=0.6" in sets
    assert "activity.decay_shift=10" in sets and front == 0.4
    def run(arena, band, collisions, regions=0, escaped=0):
        return {"arena": arena, "in_band_last_500s": band, "collisions": collisions,
                "regions": regions, "escaped": escaped}
    runs = [run("exp1", 0.97, 0), run("exp2", 0.91, 2), run("exp1", 0.99, 1),
            run("exp3", 0.50, 0, regions=2, escaped=1)]    # exp3's band is not scored
    assert objective_value(runs, collision_penalty=0.02, cul_de_sac_penalty=0.0) == \
        pytest.approx(0.91 - 0.06)
    assert objective_value(runs, collision_penalty=0.0, cul_de_sac_penalty=0.05) == \
        pytest.approx(0.91 - 0.05)
    runs.append(run("exp3", 0.99, 1, regions=2, escaped=0))
    assert objective_value(runs, collision_penalty=0.02, cul_de_sac_penalty=0.05) == \
        pytest.approx(0.91 - 0.08 - 0.15)


def test_search_answers_a_setting_measured_before_from_its_trial():
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize")
    space = {"a": [1, 2], "b": [True, False]}

    def ask(a, b, runs=None, value=None):
        study.enqueue_trial({"a": a, "b": b})
        t = study.ask()
        choice = {k: t.suggest_categorical(k, v) for k, v in space.items()}
        if runs is not None:
            t.set_user_attr("runs", runs)
            study.tell(t, value)
        return t, choice

    first, _ = ask(1, True, runs=[{"in_band_last_500s": 0.9, "collisions": 0}], value=0.9)
    ask(2, True, runs=[{"in_band_last_500s": 0.5, "collisions": 0}], value=0.5)
    _, choice = ask(1, True)
    assert measured_before(study.get_trials(deepcopy=False), choice).number == first.number
    _, other = ask(1, False)
    assert measured_before(study.get_trials(deepcopy=False), other) is None   # never completed


def test_a_continued_study_draws_new_settings():
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = {k: [0, 1, 2, 3] for k in "abcd"}

    def draw(study, n):
        study.sampler = continued_sampler(study, 0)
        study.optimize(lambda t: sum(t.suggest_categorical(k, v) for k, v in space.items()),
                       n_trials=n)
        return [t.params for t in study.trials[-n:]]

    study = optuna.create_study(direction="maximize")
    first = draw(study, 4)
    again = draw(study, 4)                      # the same seed, continued
    assert first == draw(optuna.create_study(direction="maximize"), 4)   # reproducible
    assert all(p not in first for p in again)


def test_make_experiments_keeps_the_figures_across_seeds():
    from sim.research.experiments import keep_across_seeds
    old = "# Results\n\nold table\n\n## Across seeds\n\n| measured |\n"
    assert keep_across_seeds("# Results\n\nnew table\n", old) == \
        "# Results\n\nnew table\n\n## Across seeds\n\n| measured |\n"
    assert keep_across_seeds("# Results\n\nnew table\n", "# Results\n\nold\n") == \
        "# Results\n\nnew table\n"


def test_ablate_runs_each_row_alone_and_writes_partial_rows(monkeypatch, tmp_path, capsys):
    import sim.research.ablate as ab
    from sim.research.departures import Setting, restore
    ran = []
    band = {"nolimiter": 0.90, "restore=front_offset_nolimiter": 0.80,
            "restore=epoch_nolimiter": 0.97}

    def run_seed(params, seed, duration, front, speeds, limiter, out, noise):
        ran.append((out.name, seed, front))
        assert limiter is False and noise == 1.0
        return seed, {e: _summary(band[out.name], regions={"A": True} if e == "exp3" else {})
                      for e in ("exp1", "exp2", "exp3")}
    monkeypatch.setattr(ab, "_run_seed", run_seed)
    # seed 6 of the base is already there, run earlier at this duration
    stored = {e: _summary(0.90, regions={"A": True} if e == "exp3" else {})
              for e in ("exp1", "exp2", "exp3")}
    monkeypatch.setattr(ab, "_stored", lambda *a: stored
                        if (a[6].name, a[1]) == ("nolimiter", 6) else None)
    assert ab.main(["--only", "epoch", "--only", "front_offset", "--seeds", "5,6", "--duration",
                    "10", "--jobs", "1", "--out", str(tmp_path / "runs"), "--table-dir",
                    str(tmp_path / "t"), "--no-progress"]) == 0
    front = "restore=front_offset_nolimiter"     # the front of the body (Sec. III-A)
    assert ran == [("nolimiter", 5, 0.3), ("restore=epoch_nolimiter", 5, 0.3),
                   ("restore=epoch_nolimiter", 6, 0.3), (front, 5, pytest.approx(0.192)),
                   (front, 6, pytest.approx(0.192))]
    text = (tmp_path / "t" / "departures.md").read_text()
    row = next(ln for ln in text.splitlines() if ln.startswith("| front_offset |"))
    assert "| 80.0% / 80.0% (-10.0), 0 coll. |" in row
    row = next(ln for ln in text.splitlines() if ln.startswith("| epoch |"))
    assert "| 97.0% / 97.0% (+7.0), 0 coll. |" in row
    assert "| relearning |" in text and "not measured" in text
    assert (tmp_path / "t" / "in_band.png").exists()
    assert restore(Setting(limiter=False), "hysteresis").restored == ("hysteresis",)
