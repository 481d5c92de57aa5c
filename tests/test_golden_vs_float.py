"""The golden model tracks the float reference: over 200 s of varied sensor input the active
neuron of every cluster and the motor command agree on at least 99% of ticks."""

import pytest

from model.golden_vs_float import compare

# the module fixture is built once: every test of this module in one xdist process
pytestmark = pytest.mark.xdist_group("test_golden_vs_float")


@pytest.fixture(scope="module")
def report():
    rep = compare(seconds=200.0, seed=0)
    print(rep.summary())
    return rep


def test_active_neurons_agree(report):
    assert report.ticks >= 200_000
    assert report.all_active_agree / report.ticks >= 0.99


def test_motor_commands_agree(report):
    assert report.motor_agree / report.ticks >= 0.99


def test_layer1_state_errors_are_rounding_sized(report):
    # receptor-driven synapses see identical spike trains: they differ by rounding only
    for cls in ("front_near", "front_far", "side_near", "side_mid", "side_far"):
        for var in ("x", "y", "U1"):
            assert report.max_err[f"synapse {var} ({cls})"] < 2e-6, (var, cls)
    assert report.max_err["ASE (nA)"] < 0.01
