"""What a golden model's active neurons stand for, in the paper's letters (`PerceivedSituations`):
read by the perceiving references (`sim.backends.oracle`) and by the perception measurements
(`sim.research.perception`, `sim.research.step_response`)."""

from __future__ import annotations

from model import topology as T
from model.controller import Controller, situations
from model.frame import Side

__all__ = ["PerceivedSituations"]

_LAYER_CLUSTERS = {2: T.C_L2, 3: T.C_L3, 4: T.C_L4}


class PerceivedSituations:
    """What a golden model's active neurons stand for, in the paper's letters: orientation
    I/J/K, front D/E, side A-C (left) or F-H (right); the grown network's part is re-read when
    it has grown."""

    def __init__(self, golden: Controller):
        self.golden = golden
        self._grown = None
        self._l2: dict = {}
        self._l3: dict = {}   # (cluster, index) -> situation of layer-3 (and layer-4) neuron i

    def winner(self, layer: int, follow: Side) -> int:
        """Index within its cluster of the follow side's active layer-2, -3 or -4 neuron (-1:
        none)."""
        c = _LAYER_CLUSTERS[layer][int(follow)]
        return int(self.golden.state.active[c]) - T.CLUSTER_BASE[c]

    def of_layer(self, layer: int, follow: Side) -> str | None:
        """The situation of the follow side's active neurons of layer 1 ("IEF"), 2 (its front
        and side, "EF"), 3 or 4 ("IEF"); None while there is none or it is not yet grown."""
        side = int(follow)
        if layer == 1:
            active = self.golden.state.active
            neurons = [int(active[c]) for c in (T.C_ORIENT, T.C_FRONT, (T.C_LEFT, T.C_RIGHT)[side])]
            return None if min(neurons) < 0 else "".join(T.L1_NAMES[n] for n in neurons)
        self._network()
        table = self._l2 if layer == 2 else self._l3
        name = table.get((("left", "right")[side], self.winner(layer, follow)))
        return None if name is None or "?" in name else name

    def _network(self) -> None:
        S = self.golden.state
        grown = (int(S.cnt2.sum()), int(S.cnt3.sum()))
        if grown != self._grown:
            self._grown = grown
            net = self.golden.stats()["network"]
            self._l2 = {(e["cluster"], e["index"]): e["front"] + e["side"] for e in net["l2"]}
            self._l3 = situations(net)
