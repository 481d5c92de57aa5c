"""sim.research.perception: the layers' active neurons against the layer-1 situation, on a short
run."""

import pytest

from sim.loop import run_experiment
from sim.research.perception import FrameRecorder, PerceptionProbe, replay


def test_layers_mostly_name_the_layer1_situation():
    probe = PerceptionProbe(seed=0, warmup_s=20.0)
    run_experiment("exp1", probe, duration_s=60, seed=0)
    a = probe.agreement()
    assert 3000 < a["steps"] <= 4000          # 10-ms steps after the warm-up, L1 active
    # chance would be about 1/6 for layer 2 (6 front/side pairs) and 1/18 for layers 3 and 4
    assert a["l2"] > 0.5 and a["l3"] > 0.3 and a["l4"] > 0.2
    assert 0.0 < a["l1_changes"] < 0.1        # the situation holds for more than 10 steps


def test_replaying_the_loop_s_own_frames_gives_the_same_counts():
    # the golden model is deterministic: fed the frames it was given in the loop, open loop, a
    # fresh probe must see the same network and count the same agreements
    looped = FrameRecorder(PerceptionProbe(seed=0, warmup_s=10.0))
    r = run_experiment("exp1", looped, duration_s=30, seed=0)
    replayed = replay(looped.frames, PerceptionProbe(seed=0, warmup_s=10.0), period_ms=r.period_ms)
    assert len(looped.frames) == r.steps
    assert replayed.agreement() == looped.controller.agreement()
    assert replayed.agreement()["steps"] > 1000


def test_warmup_is_validated():
    with pytest.raises(ValueError, match="-1"):
        PerceptionProbe(warmup_s=-1)


def test_cli_replays_another_backend_s_frames(capsys):
    from sim.research.perception import main
    assert main(["--frames-of", "oracle", "--duration", "20", "--warmup", "5"]) == 0
    out = capsys.readouterr().out
    assert "oracle's (replayed) trajectory" in out and "l4_vs_l3" in out
