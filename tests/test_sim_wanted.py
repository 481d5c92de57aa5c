"""sim.wanted: the reward rules' table by letters, and a run's learned movements against it."""

import pytest

from model.controller import situations
from model.frame import Side
from sim.loop import run_experiment
from sim.wanted import learned_as_wanted, wanted_for

# docs/learning.md's table, right-wall following, and with the front near the turn away alone
RIGHT = {"JEF": "forward+left", "IEF": "forward+left", "KEF": "forward",
         "JEG": "forward", "IEG": "forward+left", "KEG": "forward+right",
         "JEH": "forward+right", "IEH": "forward", "KEH": "forward+right",
         **{o + "D" + s: "left" for o in "IJK" for s in "FGH"}}
MIRROR = {"F": "A", "G": "B", "H": "C", "left": "right", "right": "left"}


@pytest.mark.parametrize("situation, move", RIGHT.items())
def test_wanted_for_reads_the_letters(situation, move):
    assert wanted_for(situation, Side.RIGHT).label == move
    mirrored = situation[:2] + MIRROR[situation[2]]
    want_left = "+".join(MIRROR.get(part, part) for part in move.split("+"))
    assert wanted_for(mirrored, Side.LEFT).label == want_left


@pytest.mark.parametrize("bad", ["JEA", "JE", "JEGG", "XEG", "JXG", "", None, "J?G"])
def test_wanted_for_refuses_what_is_not_a_right_side_situation(bad):
    with pytest.raises(ValueError, match="not a situation of the right side"):
        wanted_for(bad, Side.RIGHT)


def entry(index, situation, move, cluster="right", complete=True):
    return {"cluster": cluster, "index": index, "situation": situation, "move": move,
            "complete": complete}


def test_learned_as_wanted_counts_the_follow_side_s_completed_neurons():
    learned = [entry(0, "JEG", "forward+right"), entry(1, "IEG", "forward+left"),
               entry(2, "JDF", "forward", complete=False),     # still learning: not counted
               entry(3, "JE??", "forward"),                    # situation unknown: not counted
               entry(0, "JEB", "forward+left", cluster="left")]  # the other side
    got = learned_as_wanted(learned, Side.RIGHT)
    assert got == {"completed": 2, "as_wanted": 1,
                   "differ": [{"index": 0, "situation": "JEG", "move": "forward+right",
                               "wanted": "forward"}]}
    assert learned_as_wanted(learned, Side.LEFT)["differ"][0]["wanted"] == "forward"
    assert learned_as_wanted([], Side.RIGHT) == {"completed": 0, "as_wanted": 0, "differ": []}


def test_a_golden_run_reports_its_neurons_situations_and_the_comparison():
    r = run_experiment("exp1", "golden", duration_s=120.0, seed=0)
    stats, summary = r.stats, r.summary()
    names = situations(stats["network"])
    assert stats["learned"], "no layer-4 neuron fired in 120 s"
    for e in stats["learned"]:
        assert e["situation"] == names[(e["cluster"], e["index"])]
    done = [e for e in stats["learned"] if e["cluster"] == "right" and e["complete"]]
    assert done, "no layer-4 neuron completed learning in 120 s"
    w = summary["learned_as_wanted"]
    assert w["completed"] == len(done)
    assert w["as_wanted"] == sum(RIGHT[e["situation"]] == e["move"] for e in done)
