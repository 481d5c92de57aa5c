"""The plot functions, on a hand-made stats dict in the controller's format."""

import numpy as np
import pytest

from model.frame import Side
from sim.output import plots
from sim.world.arena import load_arena

STATS = {
    "layer_counts": {"l2_left": 1, "l2_right": 2, "l3_left": 1, "l3_right": 3,
                     "l4_left": {"connected": 1, "fired": 0, "completed": 0},
                     "l4_right": {"connected": 3, "fired": 2, "completed": 1}},
    "learned": [
        {"cluster": "right", "index": 0, "move": "forward+right", "ase": [110.0, 97.2, 108.4],
         "cut": [False, True, False], "complete": True},
        {"cluster": "right", "index": 2, "move": "forward+left+right", "ase": [104.0, 100.0, 100.0],
         "cut": [False, False, False], "complete": False},
    ],
    "ase_log": [
        {"tick": 1000 * k, "cluster": "right", "index": 0, "movement": m, "epoch": e, "ase": a}
        for k, (m, e, a) in enumerate([("forward", 1, 110.0), ("right", 1, 114.243),
                                       ("forward", 2, 109.9), ("right", 2, 109.857),
                                       ("left", 1, 97.2429), ("right", 3, 108.429),
                                       ("forward", 3, 109.9)])
    ],
    "network": {
        "l2": [{"cluster": "left", "index": 0, "front": "E", "side": "B"},
               {"cluster": "right", "index": 0, "front": "E", "side": "G"},
               {"cluster": "right", "index": 1, "front": "D", "side": "F"}],
        "l3": [{"cluster": "left", "index": 0, "orient": "J", "l2": 0},
               {"cluster": "right", "index": 0, "orient": "J", "l2": 0},
               {"cluster": "right", "index": 1, "orient": "I", "l2": 1},
               {"cluster": "right", "index": 2, "orient": "K", "l2": 0}],
    },
}


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_controller_plots(tmp_path):
    assert _is_png(plots.plot_learned_ase(STATS, cluster="right", path=tmp_path / "f20.png"))
    assert _is_png(plots.plot_ase_epochs(STATS, cluster="right", index=0,
                                         path=tmp_path / "f21.png"))
    assert _is_png(plots.plot_network(STATS, path=tmp_path / "sub" / "f23.png"))
    # a cluster with nothing learned still draws (empty axes)
    assert _is_png(plots.plot_learned_ase(STATS, cluster="left", path=tmp_path / "f20l.png"))


def test_run_plots(tmp_path):
    arena = load_arena("exp1")
    t = np.arange(0, 100, 0.01)
    x, y = 2.5 + 0.1 * t, np.ones_like(t)
    assert _is_png(plots.plot_proximity(t, 1.0 + 0.1 * np.sin(t), follow=Side.RIGHT,
                                        path=tmp_path / "prox.png"))
    assert _is_png(plots.plot_path(arena, x, y, path=tmp_path / "path.png"))


def test_plot_inputs_are_checked(tmp_path):
    with pytest.raises(ValueError, match="cluster must be 'left' or 'right', not 'up'"):
        plots.plot_learned_ase(STATS, cluster="up", path=tmp_path / "x.png")
    with pytest.raises(ValueError, match="no entry for layer-4 neuron 5 of the right cluster"):
        plots.plot_ase_epochs(STATS, cluster="right", index=5, path=tmp_path / "x.png")
    broken = {**STATS, "network": {"l2": STATS["network"]["l2"],
                                   "l3": [{"cluster": "left", "index": 0, "orient": "I", "l2": 4}]}}
    with pytest.raises(ValueError, match="names layer-2 neuron 4"):
        plots.plot_network(broken, path=tmp_path / "x.png")
