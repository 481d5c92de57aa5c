"""sim.research.step_response: how long each layer takes to name a new side class, on a short
schedule."""

import numpy as np
import pytest

from model import topology as T
from model.controller import make_controller
from model.frame import Side
from model.params import DEFAULT
from sim.research.step_response import (GROW, RAMPS, SIDE_M, STEPS, _frame, _settled, main,
                                        ramp_crossings, steady_spikes, step_responses)


def test_settled_is_the_first_tick_of_the_final_agreeing_run():
    assert _settled(list("xxaaxaaa"), "a") == 5
    assert _settled(list("aaaa"), "a") == 0
    assert _settled(list("aaax"), "a") is None


def test_layer1_latency_and_spikes_match_a_second_run_recorded_by_the_kernel():
    # the same schedule on a second golden model, its active neurons recorded by run_trace: the
    # follow side's side cluster must hold the new class's neuron (front E and orientation J
    # do not change) from the reported tick on, and not on the tick before; and the old and new
    # class neurons' spikes counted again
    steps = step_responses(follow=Side.RIGHT, hold_s=2.0, grow_s=3.0)
    assert [(s.before, s.after) for s in steps] == list(zip(STEPS, STEPS[1:]))
    golden = make_controller("golden", seed=0)
    for side_class in GROW:
        golden.run(_frame(SIDE_M[side_class], Side.RIGHT), 3000)
    classes = tuple(SIDE_M)                       # near, target, far: the side neurons' order
    for s in steps:
        actives = np.zeros((2000, T.N_CLUSTERS), np.int64)
        old, new = (T.SIDE_NEURONS[1][classes.index(c)] for c in (s.before, s.after))
        spikes = [0, 0]
        for t in range(2000):
            golden.run_trace(_frame(SIDE_M[s.after], Side.RIGHT), 1, actives=actives[t:t + 1])
            spikes = [spikes[0] + golden.state.spk_out[old], spikes[1] + golden.state.spk_out[new]]
        assert (s.old_spikes, s.new_spikes) == tuple(spikes)
        want = (T.ORIENT_NEURONS[1], T.FRONT_NEURONS[1], new)
        named = [tuple(a[[T.C_ORIENT, T.C_FRONT, T.C_RIGHT]]) == want for a in actives]
        if s.latency_ms[0] is None:
            assert not named[-1]
        else:
            assert all(named[s.latency_ms[0]:])
            assert s.latency_ms[0] == 0 or not named[s.latency_ms[0] - 1]


def test_steady_spikes_count_each_side_neuron_of_a_held_distance():
    # at a distance in the middle of a class its own neuron fires on every receptor spike:
    # 4 s / ISI of (15), give or take the window's edge
    r = DEFAULT.receptors
    isi = {d: r.isi_at_zero_ms + r.isi_per_m * d for d in (0.6, 1.4)}
    counts = steady_spikes((0.6, 1.4), follow=Side.LEFT, settle_s=5.0, count_s=4.0)
    assert abs(counts[0.6][0] - 4000 / isi[0.6]) <= 1 and abs(counts[1.4][2] - 4000 / isi[1.4]) <= 1
    assert counts[0.6][2] == 0 and counts[1.4][0] == 0     # the far end's neuron stays silent


def test_a_ramp_names_the_far_class_no_sooner_than_its_full_rate_boundary():
    # model.md's calibration: the target neurons fire on every receptor spike at 178-182 ms, so
    # the far class is named no sooner than the distance (15) gives 182 ms; the near class, with
    # the 256-ms activity trace, up to 6 cm before 178 ms' distance on the way in (0.953 m at
    # 2 cm/s); each ramp ends inside the next class, where it must be named
    r = DEFAULT.receptors
    at = lambda isi_ms: (isi_ms - r.isi_at_zero_ms) / r.isi_per_m   # noqa: E731
    far, back_from_far, near, back_from_near = ramp_crossings(0.02, grow_s=4.0, hold_s=4.0)
    assert [w for _, _, w in RAMPS] == ["far", "target", "near", "target"]
    assert at(182) <= far <= 1.45 and 1.0 <= back_from_far <= at(183)
    assert 0.6 <= near <= at(178) + 0.06 and at(177) <= back_from_near <= 1.0
    with pytest.raises(ValueError, match="rate_m_s must be positive, not 0"):
        ramp_crossings(0)


def test_hold_and_grow_are_validated():
    with pytest.raises(ValueError, match="hold_s.*0.5"):
        step_responses(hold_s=0.5)
    with pytest.raises(ValueError, match="grow_s.*nan"):
        step_responses(grow_s=float("nan"))


def test_cli_prints_one_row_per_step(capsys):
    assert main(["--hold", "1.5", "--follow", "left"]) == 0
    out = capsys.readouterr().out
    assert out.count(" -> ") == len(STEPS) - 1 and "old / new neuron" in out
    assert out.count(" cm/s ") == 3 and "first names the next class" in out
    assert main(["--hold", "0"]) == 2
