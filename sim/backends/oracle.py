"""Rule-based reference controllers: each situation's wanted movement, applied without learning.

They measure what the robot's movements and the SNN's perception allow, apart from learning
(docs/learning.md). Each drives with the wanted movement of a situation (`sim.wanted`: the
movement the reward rules keep when it is learned from that situation), read from:

* backend ``oracle`` (`SituationOracle`): the situation of the instantaneous sensor frame,
  against the boundaries of the turn reward's regimes (`LearningParams.turn_near_m` for the
  front, `turn_near_m` / `turn_far_m` for the side: by default 0.95 / 1.15 m, where the
  layer-1 classes lie, `ReceptorParams.isi_at_zero_ms`; the paper's 0.9 / 1.1 m, Sec. III-A);
* backend ``oracle-snn`` (`PerceivedOracle`): the situation the golden model perceives, its
  active layer-1 neurons (front, follow side, orientation clusters), with the SNN's lag;
* backend ``oracle-l2`` (`PerceivedOracle(layer=2)`): the front and side of the follow side's
  layer-2 winner with the orientation of layer 1 (the two inputs layer 3 fuses), and backend
  ``oracle-l3`` (`PerceivedOracle(layer=3)`): the situation of its layer-3 winner; with the
  others they show where between layers 1 and 4 the perception's lag arises;
* backend ``oracle-l4`` (`PerceivedOracle(layer=4)`): the situation of the follow side's
  layer-4 winner, the neuron whose learned movement the controller would take (layer-4 neuron i
  stands for the situation of layer-3 neuron i; `sim.perceived.PerceivedSituations`).

`PerceivedOracle` also drives another table than the wanted one (``table``: a learned run's,
`sim.research.final_table`), with the wanted movement for the situations it does not hold. A cell
with no movement (`Move.NONE`: a learned neuron with every connection cut) continues the command
before it, as the network does: such a winner sends layer 5 no spike, so the latched movement
goes on (`model.blocks.motor`). Read as "stand still", it would stop the robot where it is and
keep it in the band without following the wall.
"""

from __future__ import annotations

from model.blocks.receptors import orientation
from model.controller import make_controller
from model.frame import Move, SensorFrame, Side
from model.params import DEFAULT, ControllerParams
from sim.perceived import PerceivedSituations
from sim.wanted import (FRONT_FAR, FRONT_NEAR, SIDE_FAR, SIDE_NEAR, SIDE_TARGET, wanted_for,
                        wanted_move)

__all__ = ["REFERENCES", "SituationOracle", "PerceivedOracle", "make_oracle"]

REFERENCES = ("oracle", "oracle-snn", "oracle-l2", "oracle-l3", "oracle-l4")   # `make_oracle`'s
_LAYER_OF = {"oracle-snn": 1, "oracle-l2": 2, "oracle-l3": 3, "oracle-l4": 4}


class SituationOracle:
    """Backend ``oracle``: `wanted_move` of the instantaneous frame's situation.

    Parameters (keyword-only): ``params``, whose `LearningParams.turn_near_m` / `turn_far_m`
    give the boundaries (the front's near one is turn_near_m)."""
    backend = "oracle"

    def __init__(self, *, params: ControllerParams = DEFAULT):
        if not isinstance(params, ControllerParams):
            raise TypeError(f"params must be a ControllerParams, not {params!r}")
        self.near_m = params.learning.turn_near_m
        self.far_m = params.learning.turn_far_m

    def situation(self, frame: SensorFrame) -> tuple[int, int, int]:
        front = FRONT_NEAR if frame.d_front < self.near_m else FRONT_FAR
        d = frame.d_side
        side = SIDE_NEAR if d < self.near_m else SIDE_FAR if d > self.far_m else SIDE_TARGET
        return orientation(frame.closest_sonar, int(frame.follow)), front, side

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        return wanted_move(*self.situation(frame), frame.follow)

    def stats(self) -> dict:
        return {"layer_counts": {}, "learned": []}


def _is_situation(name, side: Side) -> bool:
    try:
        wanted_for(name, side)
    except ValueError:
        return False
    return True


class PerceivedOracle:
    """Backends ``oracle-snn`` (layer 1), ``oracle-l2``, ``oracle-l3`` and ``oracle-l4``:
    `wanted_move` of the situation the golden model's active neurons of that layer stand for
    (layer 2: its front and side, with layer 1's orientation), after each period's ticks; forward
    while there is none (no active neuron, or one not yet grown).

    Parameters (keyword-only): ``seed`` and ``params`` of the golden model, ``layer`` 1-4,
    ``table``: situation ("IEH") -> the movement to take there instead of the wanted one
    (`Move.NONE`: the command before it goes on)."""

    def __init__(self, *, seed: int = 0, params: ControllerParams = DEFAULT, layer: int = 1,
                 table: dict[str, Move] | None = None):
        if layer not in _LAYER_OF.values():
            raise ValueError(f"layer must be 1, 2, 3 or 4, not {layer!r}")
        self.table = dict(table or {})
        for name, move in self.table.items():
            if not any(_is_situation(name, side) for side in Side):
                raise ValueError(f"table: not a situation of either side: {name!r}")
            if not isinstance(move, Move):
                raise TypeError(f"table[{name!r}] must be a Move, not {move!r}")
        self.golden = make_controller("golden", seed=seed, params=params)
        self.seen = PerceivedSituations(self.golden)
        self.layer = layer
        self.backend = next(name for name, n in _LAYER_OF.items() if n == layer)
        self.command = Move.FORWARD

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        self.golden.run(frame, n_ticks)
        name = self.seen.of_layer(self.layer, frame.follow)
        if self.layer == 2 and name is not None:
            seen = self.seen.of_layer(1, frame.follow)
            name = None if seen is None else seen[0] + name   # layer 1's orientation
        if name is None:
            self.command = Move.FORWARD
        elif name not in self.table:
            self.command = wanted_for(name, frame.follow)
        elif self.table[name] != Move.NONE:
            self.command = self.table[name]
        return self.command

    def stats(self) -> dict:
        return self.golden.stats()


def make_oracle(backend: str, *, seed: int = 0, params: ControllerParams = DEFAULT):
    """The reference named ``backend``, one of `REFERENCES`."""
    if backend == "oracle":
        return SituationOracle(params=params)
    if backend in _LAYER_OF:
        return PerceivedOracle(seed=seed, params=params, layer=_LAYER_OF[backend])
    raise ValueError(f"unknown reference {backend!r}; known: {', '.join(REFERENCES)}")
