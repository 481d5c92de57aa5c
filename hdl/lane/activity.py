"""The activity detector and the layer-4 gate: `model.blocks.activity.find_active` over the
traces the neuron pass writes back (each lane's candidate of a cycle), with C.act_hysteresis,
and `model.blocks.activity.gate_layer4` in CTRL0."""

from __future__ import annotations

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams

from ..consts import bits_for, check_fixed
from .common import CLUSTER_BITS, NEURON_BITS, NID

__all__ = ["Candidate", "Activity"]


class Candidate(wiring.Signature):
    """A neuron's new trace, from the neuron pass's write-back: ``valid`` only for a neuron of a
    cluster (not layer 5)."""

    def __init__(self, act_bits: int):
        super().__init__({"valid": Out(1), "cluster": Out(CLUSTER_BITS), "trace": Out(act_bits),
                          "neuron": Out(NEURON_BITS)})


class Activity(wiring.Component):
    """The active neuron of each cluster, and the gated spikes.

    The per-cluster argmax of the traces: the largest trace above 0, the lowest index among
    equal ones. Within a cluster slot order is index order (the fixed neurons take their slots in
    index order; a grown neuron's index is its layer's base plus the count grown before it, and
    it takes a slot after all of theirs), and the candidates arrive in slot order (group by
    group, lane order within a group), so among equal traces the first is the lowest index: a
    strict > decides. A lane takes part only in the clusters whose members can be in it (a fixed
    neuron's lane is fixed).

    With act_hysteresis the incumbent (last tick's active neuron, latched at the request, and its
    new trace) stays unless the argmax beats it by act_hysteresis or more; the result is written
    back into ``active`` in CTRL0. The trace is stored plus act_hysteresis (added as it is
    caught), so that the sum is off the path from the argmax result through the control steps
    (the board's critical path).

    Parameters
    ----------
    fixed : FixedParams
        act_max, act_hysteresis.
    lanes : int
        P, the candidates per cycle.
    fixed_neurons : sequence of int
        The always-live neurons in slot order (slot s is lane s % P).

    Members
    -------
    start : In(1)
        The tick request: the argmax restarts (every cluster none, best trace 0), the incumbents
        are latched.
    candidates : In(Candidate(act_bits)).array(P)
        Lane i's write-back of the cycle.
    gate : In(1)
        CTRL0: the hysteresis result is written back, the gated spikes latched.
    spk : In(N_NEURONS)
        The tick's raw spikes.
    active : Out(ArrayLayout(NID, N_CLUSTERS))
        The argmax so far (after CTRL0: `find_active`'s result).
    active_now : Out(ArrayLayout(NID, N_CLUSTERS))
        `find_active`'s result in CTRL0 (with hysteresis; ``active`` otherwise).
    spk_out : Out(N_NEURONS)
        The gated spikes (`gate_layer4`), from CTRL0 on.
    """

    def __init__(self, *, fixed: FixedParams, lanes: int, fixed_neurons):
        self._fixed = fx = check_fixed(fixed)
        self._lanes = lanes
        self._fixed_neurons = tuple(int(n) for n in fixed_neurons)
        self.act_bits = bits_for(fx.act_max)
        clusters = data.ArrayLayout(NID, T.N_CLUSTERS)
        super().__init__({
            "start": In(1), "candidates": In(Candidate(self.act_bits)).array(lanes),
            "gate": In(1), "spk": In(T.N_NEURONS),
            "active": Out(clusters, init=[-1] * T.N_CLUSTERS), "active_now": Out(clusters),
            "spk_out": Out(T.N_NEURONS)})

    def elaborate(self, platform):
        m = Module()
        fx, P = self._fixed, self._lanes
        act_bits = self.act_bits
        active = self.active
        best_a = Signal(data.ArrayLayout(act_bits, T.N_CLUSTERS), name="argmax_trace")
        with m.If(self.start):
            m.d.sync += [active.as_value().eq((1 << len(active.as_value())) - 1),
                         best_a.as_value().eq(0)]
        cand = [(c.valid, c.cluster, c.trace, c.neuron) for c in self.candidates]
        any_cand = Cat(*[ok for ok, _, _, _ in cand]).any()
        for c in range(T.N_CLUSTERS):
            _, base, size = T.CLUSTERS[c]
            members = range(base, base + size)
            if all(n in self._fixed_neurons for n in members):
                in_lanes = {self._fixed_neurons.index(n) % P for n in members}
            else:
                in_lanes = set(range(P))
            b_a, b_n = best_a[c], active[c]
            for i, (ok, c7, a, n) in enumerate(cand):
                if i not in in_lanes:
                    continue
                better = ok & (c7 == c) & (a > b_a)
                # one signal per step: the expression would otherwise grow 3^P
                nb_a = Signal(act_bits, name=f"argmax_{c}_{i}_trace")
                nb_n = Signal(NID, name=f"argmax_{c}_{i}_neuron")
                m.d.comb += [nb_a.eq(Mux(better, a, b_a)), nb_n.eq(Mux(better, n, b_n))]
                b_a, b_n = nb_a, nb_n
            with m.If(any_cand):
                m.d.sync += [best_a[c].eq(b_a), active[c].eq(b_n)]
        active_now = [active[c] for c in range(T.N_CLUSTERS)]
        if fx.act_hysteresis:
            inc = Signal(data.ArrayLayout(NID, T.N_CLUSTERS), name="incumbent",
                         init=[-1] * T.N_CLUSTERS)
            inc_ah = Signal(data.ArrayLayout(act_bits + 1, T.N_CLUSTERS),
                            name="incumbent_trace_plus_hysteresis",
                            init=[fx.act_hysteresis] * T.N_CLUSTERS)
            with m.If(self.start):
                m.d.sync += inc.eq(active)
            active_now = []
            for c in range(T.N_CLUSTERS):
                for ok, c7, a, n in cand:
                    with m.If(ok & (c7 == c) & (n == inc[c])):
                        m.d.sync += inc_ah[c].eq(a + fx.act_hysteresis)
                keep = ((active[c] != inc[c]) & (inc[c] >= 0) & (inc_ah[c] > fx.act_hysteresis)
                        & (best_a[c] < inc_ah[c]))
                now = Signal(NID, name=f"active_{c}_now")
                m.d.comb += now.eq(Mux(keep, inc[c], active[c]))
                active_now.append(now)
                with m.If(self.gate):
                    m.d.sync += active[c].eq(now)
        m.d.comb += [self.active_now[c].eq(v) for c, v in enumerate(active_now)]
        # CTRL0: layer 4's spikes but its active neuron's are cut (winner-take-all)
        winner = [active_now[T.C_L4[side]] for side in range(2)]
        with m.If(self.gate):
            gated = []
            for n in range(T.N_NEURONS):
                side = next((sd for sd in range(2)
                             if T.L4_BASE[sd] <= n < T.L4_BASE[sd] + T.N_L3), None)
                gated.append(self.spk[n] if side is None else self.spk[n] & (winner[side] == n))
            m.d.sync += self.spk_out.eq(Cat(*gated))
        return m
