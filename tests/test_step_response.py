"""sim.research.step_response: how long each layer takes to name a new side class, on a short
schedule."""

import numpy as np
import pytest

from model import topology as T
from model.controller import make_controller
from model.frame import Side
from model.params import DEFAULT
from sim.research.step_response import (GROW, RAMP_RATES_M_S, RAMPS, SIDE_M, STEPS, _frame,
                                        _settled, main, ramp_crossings, steady_spikes,
                                        step_responses)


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
    # 2 cm/s); each ramp ends inside the next class, where every layer must have settled on it
    r = DEFAULT.receptors
    at = lambda isi_ms: (isi_ms - r.isi_at_zero_ms) / r.isi_per_m   # noqa: E731
    crossings = ramp_crossings(0.02, grow_s=4.0, hold_s=4.0)
    assert [w for _, _, w in RAMPS] == ["far", "target", "near", "target"]
    far, back_from_far, near, back_from_near = (c.first_m[0] for c in crossings)
    assert at(182) <= far <= 1.45 and 1.0 <= back_from_far <= at(183)
    assert 0.6 <= near <= at(178) + 0.06 and at(177) <= back_from_near <= 1.0
    for (start, end, _), c in zip(RAMPS, crossings):
        for first, settled in zip(c.first_m, c.settled_m):
            # a layer settles no sooner than it first names the class, and before the ramp's end
            assert first is not None and settled is not None
            lo, hi = sorted((start, end))
            assert lo <= first <= hi and lo <= settled <= hi
            assert (settled - first) * (end - start) >= 0
    with pytest.raises(ValueError, match="rate_m_s must be positive, not 0"):
        ramp_crossings(0)


def test_a_ramp_settles_where_a_second_run_recorded_by_the_kernel_agrees():
    # layer 1's settled distance on the first ramp, checked on a second golden model run the
    # same way: the step after the last on which the follow side's side cluster does not hold
    # the far neuron
    rate, grow_s, hold_s = 0.02, 4.0, 4.0
    settled = ramp_crossings(rate, grow_s=grow_s, hold_s=hold_s)[0].settled_m[0]
    golden = make_controller("golden", seed=0)
    for side_class in GROW:
        golden.run(_frame(SIDE_M[side_class], Side.RIGHT), int(grow_s * 1000))
    start, end, _ = RAMPS[0]
    golden.run(_frame(start, Side.RIGHT), int(hold_s * 1000))
    far = T.SIDE_NEURONS[int(Side.RIGHT)][2]
    distances = np.linspace(start, end, round(abs(end - start) / rate * 100))
    active = []
    for d in distances:
        golden.run(_frame(float(d), Side.RIGHT), 10)
        active.append(int(golden.state.active[T.C_RIGHT]) == far)
    assert active[-1]
    last_other = int(np.flatnonzero(~np.array(active))[-1])
    assert settled == round(float(distances[last_other + 1]), 3)


def test_hold_and_grow_are_validated():
    with pytest.raises(ValueError, match="hold_s.*0.5"):
        step_responses(hold_s=0.5)
    with pytest.raises(ValueError, match="grow_s.*nan"):
        step_responses(grow_s=float("nan"))


def test_cli_prints_one_row_per_step(capsys):
    assert main(["--hold", "1.5", "--follow", "left"]) == 0
    out = capsys.readouterr().out
    assert out.count(" -> ") == len(STEPS) - 1 and "old / new neuron" in out
    assert out.count(" cm/s ") == len(RAMP_RATES_M_S) * len(RAMPS)
    assert "first names the next class" in out
    assert main(["--hold", "0"]) == 2
