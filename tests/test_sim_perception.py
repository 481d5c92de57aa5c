"""sim.perception: the layers' active neurons against the layer-1 situation, on a short run."""

import pytest

from sim.loop import run_experiment
from sim.perception import PerceptionProbe


def test_layers_mostly_name_the_layer1_situation():
    probe = PerceptionProbe(seed=0, warmup_s=20.0)
    run_experiment("exp1", probe, duration_s=60, seed=0)
    a = probe.agreement()
    assert 3000 < a["steps"] <= 4000          # 10-ms steps after the warm-up, L1 active
    # chance would be about 1/6 for layer 2 (6 front/side pairs) and 1/18 for layers 3 and 4
    assert a["l2"] > 0.5 and a["l3"] > 0.3 and a["l4"] > 0.2
    assert all(0.0 <= a[k] <= 1.0 for k in ("l2", "l3", "l4", "l4_vs_l3"))


def test_warmup_is_validated():
    with pytest.raises(ValueError, match="-1"):
        PerceptionProbe(warmup_s=-1)
