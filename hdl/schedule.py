"""Cycle schedule of one controller tick (`hdl.controller.Controller`, P lanes).

Each pass issues one group of P items per cycle (lane l takes item g P + l of group g) into the
lanes' pipelined units; the passes follow each other without draining (cycle 0 is the request):

    cycle 0                        the tick request (IDLE): frame latched, receptors advanced
    ceil(3 n_l5 / P) groups        layer-5 input accumulations: every (connection, movement)
    ceil(n_neurons / P) groups     membranes of the live neurons, traces, per-cluster argmax
    ceil(n_terminals / P) groups   synapse terminals of the live terminals
    then the later of
      CONTROL_START + CONTROL_CYCLES after the last neuron group (gating, growth, learning,
        layer-5 growth, motor latch: they need only this tick's spikes and traces, so they run
        while the terminal pass streams) and
      TERMINAL_DRAIN + 1 after the last terminal group (its last write-back)
    -> ``done`` strobes in that cycle (IDLE again, a new tick may be requested in it)

No drain between the passes is needed: the layer-5 neurons are the last items of the neuron pass
(their summed input is ready L5_DRAIN cycles after the last layer-5 group, before their
membrane stage), the neuron pass reads y (the state at the start of the tick) at most
MEMORY_READ cycles after its last group, before the first terminal write-back, and the terminal
pass takes last tick's gated spikes from a copy made at the request.

``cycles_per_tick`` (request cycle to ``done`` cycle) is a function of the network grown so far
(live neurons, live terminals, layer-4 neurons connected to layer 5, counted at the start of the
tick) and P. Every constant below comes from the units' latencies.
"""

from __future__ import annotations

from model import topology as T

from .neuron import GateInput, Layer5Input, MembraneUnit
from .synapse import SynapseUnit

__all__ = ["L5_SLOTS", "L5_DRAIN", "NEURON_DRAIN", "TERMINAL_DRAIN", "CONTROL_START",
           "CONTROL_CYCLES", "LANES", "check_lanes", "init_cycles", "INIT_CYCLES",
           "cycles_per_tick",
           "lower_bound", "updates", "live_counts", "FULL_NETWORK"]

L5_SLOTS = len(T.L5_NAMES)      # one (connection, movement) item: 3 per connected L4 neuron
MEMORY_READ = 1                 # synchronous block-RAM read: data the cycle after the address
# issue -> ase / y read -> Layer5Input -> accumulate
L5_DRAIN = MEMORY_READ + Layer5Input.LATENCY
# issue -> n_in read -> two y reads -> GateInput (other inputs delayed to match) -> MembraneUnit
NEURON_DRAIN = 2 * MEMORY_READ + GateInput.LATENCY + MembraneUnit.LATENCY
# issue -> x, y, U read -> SynapseUnit -> write-back
TERMINAL_DRAIN = MEMORY_READ + SynapseUnit.LATENCY
# CTRL0 starts the cycle after the last neuron write-back
CONTROL_START = NEURON_DRAIN + 1
# CTRL0 gate + grow + TD operands | CTRL1 V | CTRL2 delta | CTRL3 ASE | CTRL4 epoch commit, cut
# rules | CTRL5 movement start | CTRL6 motor latch, connect_layer5
CONTROL_CYCLES = 7

LANES = (1, 2, 4, 8, 16)         # powers of two: bank = slot mod P, address = slot div P

# (n_neurons, n_terminals, n_l5) of the fully grown network (model.grown.grow_fully)
FULL_NETWORK = (T.N_NEURONS, T.N_TERMINALS, T.N_L4)


def check_lanes(lanes) -> int:
    if isinstance(lanes, bool) or not isinstance(lanes, int) or lanes not in LANES:
        raise ValueError(f"lanes must be one of {LANES}, not {lanes!r}")
    return lanes


def _groups(items: int, lanes: int) -> int:
    return -(-items // lanes)


def init_cycles(lanes: int = 1) -> int:
    """After reset every memory word is rewritten with its initial value, one address per cycle
    in every bank at once: the deepest bank."""
    check_lanes(lanes)
    return max(_groups(T.N_TERMINALS, lanes), _groups(T.N_NEURONS, lanes), T.N_L4)


INIT_CYCLES = init_cycles(1)      # the one-lane controller's INIT sweep


def _check_counts(n_neurons, n_terminals, n_l5):
    for name, v, hi in (("n_neurons", n_neurons, T.N_NEURONS),
                        ("n_terminals", n_terminals, T.N_TERMINALS), ("n_l5", n_l5, T.N_L4)):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
            raise ValueError(f"{name} must be an integer 0-{hi}, not {v!r}")
    if n_neurons < 1 or n_terminals < 1:
        raise ValueError("the neuron and terminal passes need at least one live item "
                         "(layer 1 is always live)")


def cycles_per_tick(n_neurons: int, n_terminals: int, n_l5: int, lanes: int = 1) -> int:
    """Clock cycles from a tick request (cycle 0) to its ``done`` strobe.

    n_neurons: live neurons (``n_live``), n_terminals: live terminals (``t_live``), n_l5: layer-4
    neurons connected to layer 5 (``l5_conn``), all at the start of the tick; lanes: P."""
    check_lanes(lanes)
    _check_counts(n_neurons, n_terminals, n_l5)
    before_terminals = _groups(L5_SLOTS * n_l5, lanes) + _groups(n_neurons, lanes)
    return before_terminals + max(CONTROL_START + CONTROL_CYCLES,
                                  _groups(n_terminals, lanes) + TERMINAL_DRAIN + 1)


def updates(n_neurons: int, n_terminals: int, n_l5: int) -> int:
    """Work items of a tick, each occupying one lane for one cycle: neuron (membrane) updates,
    synapse-terminal updates and the 3 n_l5 layer-5 input accumulations (each a y x ASE
    product on a lane's Layer5Input)."""
    _check_counts(n_neurons, n_terminals, n_l5)
    return n_neurons + n_terminals + L5_SLOTS * n_l5


def lower_bound(n_neurons: int, n_terminals: int, n_l5: int, lanes: int = 1) -> int:
    """ceil(updates / P): cycles of a tick if every lane retired one update every cycle."""
    check_lanes(lanes)
    return _groups(updates(n_neurons, n_terminals, n_l5), lanes)


def live_counts(state) -> tuple[int, int, int]:
    """(n_neurons, n_terminals, n_l5) of a golden `model.controller.State`."""
    return int(state.n_live.sum()), int(state.t_live.sum()), int(state.l5_conn.sum())
