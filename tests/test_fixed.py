"""Fixed-point contract: constants derived from the floats, receptor timing exact, saturation."""

import numpy as np
import pytest

from model import golden
from model.controller import GoldenController
from model.fixed import CONST_BITS, F_MEM, MEM_MAX, ONE, const, derive, mulc
from model.params import DEFAULT, NeuronParams, SynapseClass


def test_const_precision_and_errors():
    for c in (1 / 3, 1 / 40, 1 / 826, 1 / 4000, 0.99, 0.1345):
        k, s = const(c)
        assert k < 2 ** CONST_BITS and k >= 2 ** (CONST_BITS - 1)
        assert abs(k / 2 ** s - c) / c < 2.0 ** -(CONST_BITS - 1)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="positive"):
            const(bad)


def test_mulc_rounds_half_up_and_floors_negatives():
    assert mulc(3, 1, 1) == 2       # 1.5 -> 2
    assert mulc(-3, 1, 1) == -1     # -1.5 -> -1 (half up)
    assert mulc(5, 1, 2) == 1       # 1.25 -> 1


def test_receptor_period_is_exact_isi():
    fx = derive(DEFAULT)
    for d_mm in range(0, 2001):
        period = fx.phase_at_zero + fx.phase_per_mm * d_mm
        # (15): ISI = 20 d + 160 ms
        assert period / fx.phase_step == pytest.approx(160 + 20 * d_mm / 1000, abs=1e-12)
    assert list(fx.orient_phase // fx.phase_step) == [160, 180, 200]                       # (8)


def test_thresholds_derive_from_float_params():
    fx = derive(DEFAULT)
    cls = DEFAULT.synapse("side_mid")
    theta = DEFAULT.neuron.threshold_mv / (DEFAULT.neuron.r_in_mohm * cls.ase_na)
    i = [c.name for c in DEFAULT.synapses].index("side_mid")
    assert fx.theta[i] == round(theta * 2 ** F_MEM)
    changed = derive(DEFAULT.with_synapse("side_mid", ase_na=2 * cls.ase_na))
    assert changed.theta[i] == round(theta / 2 * 2 ** F_MEM)


def test_membrane_saturates():
    ctrl = GoldenController()
    nref = np.zeros(1, np.int64)
    K, C = ctrl.class_table, ctrl.consts
    l5 = [c.name for c in DEFAULT.synapses].index("layer5")
    K2 = K.copy()
    K2[l5, 8] = MEM_MAX + 1          # a threshold it can never reach
    v = 0
    for _ in range(5000):
        v, fired = golden.neuron.step(v, nref, 0, 4 * MEM_MAX, l5, K2, C)
        assert not fired
    assert v == MEM_MAX


@pytest.mark.parametrize("decay_shift", [8, 9, 12])
def test_activity_trace_saturates(decay_shift):
    """A spike every tick: the counter settles at its fixed point (below the width's maximum
    with the default's 256-ms trace) or saturates there (longer traces), never beyond."""
    from dataclasses import replace

    from model.blocks import activity
    params = replace(DEFAULT, activity=replace(DEFAULT.activity, decay_shift=decay_shift))
    ctrl = GoldenController(params=params)
    act = np.zeros(1, np.int64)
    top = 0
    for _ in range(100_000):
        activity.update_trace(act, 0, 1, ctrl.consts)
        top = max(top, int(act[0]))
    assert top <= ctrl.consts.act_max
    # a - ceil(a / 2^s) + inc = a wherever (inc - 1) 2^s < a <= inc 2^s
    inc = DEFAULT.activity.increment
    low, high = (inc - 1) << decay_shift, min(inc << decay_shift, ctrl.consts.act_max)
    if low >= ctrl.consts.act_max:
        assert act[0] == ctrl.consts.act_max                      # saturated
    else:
        assert low < act[0] <= high


def test_synapse_state_stays_in_range_under_back_to_back_spikes():
    ctrl = GoldenController()
    K = ctrl.class_table
    for c in range(K.shape[0]):
        x, y, u = ONE, 0, 0
        for t in range(3000):
            x, y, u = golden.synapse.step(x, y, u, 1 if t % 2 == 0 else 0, c, K)
            assert 0 <= x <= ONE and 0 <= y < ONE and 0 <= u <= ONE and x + y <= ONE


def test_impossible_parameters_are_refused():
    with pytest.raises(ValueError, match="u_se"):
        SynapseClass("bad", 1.5, 100.0, 100.0, 3.0, 1.0, "test")
    with pytest.raises(ValueError, match="tau_rec_ms"):
        SynapseClass("bad", 0.5, -1.0, 100.0, 3.0, 1.0, "test")
    with pytest.raises(ValueError, match="reset_mv"):
        NeuronParams(threshold_mv=10.0, reset_mv=12.0)
    with pytest.raises(ValueError, match="synapses"):
        type(DEFAULT)(synapses=DEFAULT.synapses[:3])


def test_ase_cap_that_would_overflow_the_membrane_is_refused():
    from dataclasses import replace
    big = replace(DEFAULT, learning=replace(DEFAULT.learning, ase_max_na=400.0))
    with pytest.raises(ValueError, match="ase_max_na=400.0"):
        derive(big)
