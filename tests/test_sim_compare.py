"""`make compare`'s page (sim.verification.comparison_page) on short runs, and the trace plots'
choice of spike."""

from __future__ import annotations

import json

import numpy as np
import pytest

from html_links import check_page
from sim.verification.trace_plots import chosen_spike

# with the RTL loop's tests: the Verilated library is built once per process group
pytestmark = pytest.mark.xdist_group("test_rtl_loop")


def test_chosen_spike_is_the_one_nearest_the_middle():
    t = np.arange(1, 1001) / 1000.0
    spikes = np.zeros(1000, bool)
    assert chosen_spike(t, spikes) is None
    spikes[[99, 449, 899]] = True
    assert chosen_spike(t, spikes) == pytest.approx(0.45)


def test_compare_page_links_every_plot_and_nothing_missing(tmp_path):
    from sim.verification import comparison_page
    from sim.loop import run_experiment
    from sim.output.files import write_run
    run_dir = write_run(run_experiment("exp1", "golden", duration_s=20.0, seed=0),
                        tmp_path / "runs", animate=False)
    curves = tmp_path / "curves"           # selectivity only: the ISI sweeps are not under test
    curves.mkdir()
    (curves / "selectivity.json").write_text(json.dumps(
        {"float": {"D": [160, 177]}, "golden": {"D": [160, 177]}}))
    out = tmp_path / "compare"
    assert comparison_page.main(["--out", str(out), "--trace-seconds", "2",
                                 "--float-seconds", "2", "--run-dir", str(run_dir),
                                 "--curves", str(curves)]) == 0
    local, problems = check_page(out / "index.html")
    assert problems == []
    assert {"raster.png", "membrane.png", "synapse.png", "membrane_float.png",
            "synapse_float.png", "float_error.png", "paper/exp1_path.png"} <= set(local)
    assert json.loads((out / "trace_differences.json").read_text()) == dict.fromkeys(
        ("spk", "nv", "ty", "ase", "motor"), 0)
