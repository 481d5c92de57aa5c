"""A run's page and animation (sim.output.page, sim.output.animate), on a short golden run of
exp1."""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from html_links import check_page
from model.controller import make_controller
from model.frame import Move
from model.params import DEFAULT
from sim.output import animate
from sim.output.page import write_page
from sim.world.arena import load_arena
from sim.loop import run_experiment
from sim.output.files import write_run

# the module fixture is made once: every test of this module in one xdist process
pytestmark = pytest.mark.xdist_group("test_sim_page")

DURATION_S = 60.0
# 1-s epochs, so that a layer-4 neuron completes its learning within the short run
PARAMS = replace(DEFAULT, learning=replace(DEFAULT.learning, epoch_ms=1000))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    r = run_experiment("exp1", make_controller("golden", seed=0, params=PARAMS),
                       duration_s=DURATION_S, seed=0)
    return write_run(r, tmp_path_factory.mktemp("runs"))


def test_the_page_references_every_file_and_nothing_missing(run_dir):
    local, problems = check_page(run_dir / "index.html")
    assert problems == []
    made = {p.name for p in run_dir.iterdir() if p.name != "index.html"}
    assert set(local) == made
    assert {"animation.gif", "path.png", "proximity.png", "trajectory.csv",
            "summary.json"} <= made


def test_a_missing_file_is_a_broken_reference(run_dir, tmp_path):
    (tmp_path / "index.html").write_text((run_dir / "index.html").read_text())
    (tmp_path / "summary.json").write_text("{}")
    _, problems = check_page(tmp_path / "index.html")
    assert "broken reference 'trajectory.csv'" in problems
    assert "broken reference 'summary.json'" not in problems


def test_the_page_reports_the_measures_and_the_paper(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    text = (run_dir / "index.html").read_text()
    assert f"{s['in_band_fraction']:.1%}" in text
    assert f"{s['in_band_fraction_last_500s']:.1%}" in text
    row = "counted), last 500 s</td><td>{}</td>"
    assert row.format(f"{s['in_band_fraction_last_500s_all_round']:.1%}") in text
    assert "23 (10 left, 13 right)" in text              # the paper's exp1 layer 3
    fired = [e for e in s["learned"] if e["cluster"] == "right"]
    assert fired and s["learned_as_wanted"]["completed"]
    for e in fired:
        assert f"<tr><td>{e['index']}</td><td>{e['situation']}</td>" in text
    # one "no" per completed neuron that learned other than the wanted movement
    assert text.count("<span class='no'>no</span>") == len(s["learned_as_wanted"]["differ"])


def test_trajectory_has_the_active_layer4_neuron_and_the_learning_flag(run_dir):
    with (run_dir / "trajectory.csv").open() as f:
        rows = list(csv.DictReader(f))
    active = np.array([int(r["l4_active"]) for r in rows])
    learning = np.array([int(r["learning"]) for r in rows])
    assert set(np.unique(learning)) == {0, 1}
    assert active.min() == -1 and 0 <= active.max() < 18
    # a learning movement drives one layer-5 neuron alone
    single = {Move.FORWARD.label, Move.LEFT.label, Move.RIGHT.label}
    assert {r["move"] for r, flag in zip(rows, learning) if flag} <= single
    # while learning, the active neuron is a grown neuron of the follow side
    assert (active[learning == 1] >= 0).all()


def test_the_first_and_last_frames_show_the_robot_inside_the_arena(run_dir):
    tr = animate.read_trajectory(run_dir)
    frames = animate.frame_steps(tr["time_s"])
    arena = load_arena(run_dir / "arena.json")
    x0, y0, x1, y1 = arena.bounds()
    gif = Image.open(run_dir / "animation.gif")
    assert gif.n_frames == len(frames) == DURATION_S * animate.FPS / animate.SPEED
    for i in (0, gif.n_frames - 1):
        k = frames[i][1]
        assert x0 < tr["x_m"][k] < x1 and y0 < tr["y_m"][k] < y1      # the pose drawn
        gif.seek(i)
        rgb = np.asarray(gif.convert("RGB")).astype(int)
        near = lambda color: np.abs(rgb - color).sum(axis=2) < 40        # noqa: E731
        rows, cols = np.nonzero(near(animate.BODY_COLOR))
        wall_rows, wall_cols = np.nonzero(near(animate.WALL_COLOR))
        assert rows.size > 50                                            # the body is drawn
        assert wall_rows.min() < rows.min() and rows.max() < wall_rows.max()
        assert wall_cols.min() < cols.min() and cols.max() < wall_cols.max()
        # drawn where the trajectory puts it, the walls' extent standing for the arena's
        across = (cols.mean() - wall_cols.min()) / (wall_cols.max() - wall_cols.min())
        down = (rows.mean() - wall_rows.min()) / (wall_rows.max() - wall_rows.min())
        assert across == pytest.approx((tr["x_m"][k] - x0) / (x1 - x0), abs=0.03)
        assert down == pytest.approx((y1 - tr["y_m"][k]) / (y1 - y0), abs=0.05)


def test_a_run_written_before_the_all_round_band_gets_a_dash(run_dir, tmp_path):
    old = tmp_path / run_dir.name
    shutil.copytree(run_dir, old)
    s = json.loads((old / "summary.json").read_text())
    del s["in_band_fraction_last_500s_all_round"]
    (old / "summary.json").write_text(json.dumps(s))
    assert "counted), last 500 s</td><td>-</td>" in write_page(old).read_text()


def test_make_animate_remakes_the_gif_and_the_page(run_dir, capsys):
    gif, page = run_dir / "animation.gif", run_dir / "index.html"
    gif.unlink()
    page.unlink()
    assert animate.main([str(run_dir)]) == 0
    assert gif.stat().st_size > 10_000 and page.exists()
    assert str(page) in capsys.readouterr().out


def test_the_experiments_index_links_each_run_page(run_dir):
    from sim.research.experiments import write_index
    s = json.loads((run_dir / "summary.json").read_text())
    index = write_index(run_dir.parent, {"golden": {"exp1": s}})
    local, problems = check_page(index)
    assert problems == [] and local == ["exp1-golden/index.html"]


def test_make_sim_prints_the_page_last(tmp_path, capsys):
    from sim.__main__ import main
    assert main(["--backend", "golden", "--duration", "2", "--out", str(tmp_path),
                 "--no-progress"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last == str(tmp_path / "exp1-golden" / "index.html")
    assert check_page(tmp_path / "exp1-golden" / "index.html")[1] == []
