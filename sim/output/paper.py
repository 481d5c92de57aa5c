"""What the paper reports of its experiments (Sec. V), beside which our runs are shown: the
grown layers, the time in the band, and the movements exp1's and exp2's follow-side layer-4
neurons learned (exp3's are not given)."""

from __future__ import annotations

__all__ = ["PAPER", "PAPER_LEARNED"]

PAPER = {
    "exp1": {"l2": "6 + 6", "l3": "23 (10 left, 13 right)", "l4": "13 fired, 12 completed (right)",
             "band": "inside for the last 500 s", "collisions": "not reported"},
    "exp2": {"l2": "6 + 6", "l3": "30 in all (+5 left, +2 right)", "l4": "12 completed (left)",
             "band": "inside after 1100 s", "collisions": "not reported"},
    "exp3": {"l2": "-", "l3": "-", "l4": "-", "band": "-", "collisions": "-",
             "regions": "both cul-de-sacs escaped"},
}

# completed follow-side layer-4 neurons by learned movement (Move.label)
PAPER_LEARNED = {
    "exp1": {"forward": 2, "left": 4, "forward+left": 3, "forward+right": 3},
    "exp2": {"forward": 2, "right": 4, "forward+left": 3, "forward+right": 3},
}
