"""The movement the reward rules keep in each situation: the table of docs/learning.md.

A situation is the paper's triple of layer-1 classes for the follow side: orientation I/J/K of
(8) (facing the wall / alongside / facing away), front D/E (near / far) and side A-C on the
left, F-H on the right (near / target / far; Sec. III-A). The wanted movement of each is the one
the reward rules (12), (13) keep when it is learned from that situation: with the front near,
the turn away from the follow side alone; otherwise forward, with the turn away when too close
or facing the wall at the target distance, and the turn toward the wall when too far or facing
away from it. The rule-based references (`sim.backends.oracle`) drive with it; `learned_as_wanted`
compares a run's learned movements with it.
"""

from __future__ import annotations

from model import topology as T
from model.blocks.receptors import ORIENT_BACK, ORIENT_FRONT
from model.frame import Move, Side

__all__ = ["FRONT_NEAR", "FRONT_FAR", "SIDE_NEAR", "SIDE_TARGET", "SIDE_FAR", "wanted_move",
           "wanted_for", "learned_as_wanted"]

FRONT_NEAR, FRONT_FAR = 0, 1                     # D, E
SIDE_NEAR, SIDE_TARGET, SIDE_FAR = 0, 1, 2       # F, G, H (A, B, C on the left)


def wanted_move(orient: int, front: int, side: int, follow: Side) -> Move:
    """The movement kept in situation (orient, front, side): orient as
    `model.blocks.receptors.orientation`, front FRONT_NEAR/FAR, side SIDE_*."""
    away, toward = (Move.LEFT, Move.RIGHT) if follow == Side.RIGHT else (Move.RIGHT, Move.LEFT)
    if front == FRONT_NEAR:
        return away
    if side == SIDE_NEAR:
        return Move.FORWARD if orient == ORIENT_BACK else Move.FORWARD | away
    if side == SIDE_TARGET:
        return {ORIENT_FRONT: Move.FORWARD | away,
                ORIENT_BACK: Move.FORWARD | toward}.get(orient, Move.FORWARD)
    return Move.FORWARD if orient == ORIENT_FRONT else Move.FORWARD | toward


def wanted_for(situation: str, follow: Side) -> Move:
    """`wanted_move` of a situation in the paper's letters ("JEG"; A-C when following on the
    left, F-H on the right). Anything else is refused, naming it."""
    letters = (T.ORIENT_LETTERS, T.FRONT_LETTERS, T.SIDE_LETTERS[int(follow)])
    if not (isinstance(situation, str) and len(situation) == 3
            and all(c in allowed for c, allowed in zip(situation, letters))):
        raise ValueError(f"not a situation of the {follow.name.lower()} side: {situation!r} "
                         f"(orientation, front, side: "
                         + ", ".join("/".join(allowed) for allowed in letters) + ")")
    return wanted_move(*(allowed.index(c) for c, allowed in zip(situation, letters)), follow)


def learned_as_wanted(learned: list[dict], follow: Side) -> dict:
    """How many of the follow side's completed layer-4 neurons learned the wanted movement of
    their situation. ``learned`` is a controller's ``stats()["learned"]``, whose entries carry
    "situation" (neurons whose situation is not known, "?", are not counted). Returns
    ``completed``, ``as_wanted`` and ``differ``: the others (index, situation, move, wanted)."""
    cluster = follow.name.lower()
    done = [e for e in learned if e["cluster"] == cluster and e["complete"]
            and "?" not in e.get("situation", "?")]
    differ = []
    for e in done:
        wanted = wanted_for(e["situation"], follow).label
        if e["move"] != wanted:
            differ.append({"index": e["index"], "situation": e["situation"], "move": e["move"],
                           "wanted": wanted})
    return {"completed": len(done), "as_wanted": len(done) - len(differ), "differ": differ}
