"""Layer-1 and decision selectivity emerges from the dynamics at the paper's boundaries, in the
float reference and in the golden model (Secs. III-A, III-D): the sweep of `make curves`."""

import pytest

from model.curves import ISI_RANGE, CLUSTERS, selectivity
from model.sweep import Bench

# the module fixture is built once: every test of this module in one xdist process
pytestmark = pytest.mark.xdist_group("test_selectivity")

PAPER = {"D": (160, 177), "E": (178, 320),
         "A": (160, 177), "B": (178, 182), "C": (183, 320),
         "F": (160, 177), "G": (178, 182), "H": (183, 320),
         "I": (160, 177), "J": (178, 182), "K": (183, 320)}


@pytest.fixture(scope="module", params=["float", "golden"])
def table(request):
    bench = Bench(request.param)
    classes = {c for m in CLUSTERS.values() for c in m.values()}
    return selectivity({c: [bench.response(c, isi) for isi in ISI_RANGE] for c in classes})


def test_layer1_ranges_match_the_paper(table):
    for neuron, (lo, hi) in PAPER.items():
        assert table[neuron] == [lo, hi], neuron


def test_decision_neurons(table):
    lo_l, hi_l = table["L"]
    lo_m, hi_m = table["M"]
    assert lo_l <= 160 <= hi_l and not lo_l <= 200 <= hi_l
    assert lo_m <= 200 <= hi_m and not lo_m <= 160 <= hi_m


def test_filtering_curves_have_the_papers_shape():
    """Figs. 8, 10, 14: layer 2 flat over 160-200 and depressed beyond; layer 4 falling."""
    b = Bench("golden")
    y = lambda cls, isi: b.response(cls, isi, settle_ms=30_000, count_ms=2_000).y_max  # noqa: E731
    l2 = [y("layer2", i) for i in (160, 180, 200, 320)]
    assert max(l2[:3]) - min(l2[:3]) < 0.02 * max(l2[:3]) and l2[3] < 0.9 * min(l2[:3])
    l4 = [y("layer4", i) for i in (160, 200, 260, 320)]
    assert l4 == sorted(l4, reverse=True) and l4[-1] < 0.7 * l4[0]
