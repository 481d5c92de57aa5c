"""Cycle schedule of one controller tick (`hdl.controller.Controller`, one lane).

A tick is a fixed sequence of phases; each pass streams one item per cycle through a pipelined
unit and then drains it (the next phase starts after the pass's last write):

    cycle 0                       the tick request (IDLE): frame latched, receptors advanced
    3 n_l5 + L5_DRAIN             layer-5 input currents: every (connected L4 neuron, movement)
    n_neurons + NEURON_DRAIN      membranes of the live neurons, traces, per-cluster argmax
    n_terminals + TERMINAL_DRAIN  synapse terminals of the live terminals
    CONTROL                       gating, growth, learning, layer-5 growth, motor latch
    -> ``done`` strobes in the next cycle (IDLE again, a new tick may be requested in it)

so ``cycles_per_tick`` (request cycle to ``done`` cycle) is an affine function of the network
grown so far: the live neurons, the live terminals and the layer-4 neurons connected to layer 5,
all counted at the start of the tick. Every constant below comes from the units' latencies.
"""

from __future__ import annotations

from model import topology as T

from .neuron import GateInput, Layer5Input, MembraneUnit
from .synapse import SynapseUnit

__all__ = ["L5_SLOTS", "L5_DRAIN", "NEURON_DRAIN", "TERMINAL_DRAIN", "CONTROL_CYCLES",
           "TICK_OVERHEAD", "INIT_CYCLES", "cycles_per_tick", "live_counts", "FULL_NETWORK"]

L5_SLOTS = len(T.L5_NAMES)      # one (j, m) connection per cycle: 3 per connected L4 neuron
MEMORY_READ = 1                 # synchronous block-RAM read: data the cycle after the address
# issue -> ase / y read -> Layer5Input -> accumulate
L5_DRAIN = MEMORY_READ + Layer5Input.LATENCY
# issue -> n_in read -> two y reads -> GateInput (other inputs delayed to match) -> MembraneUnit
NEURON_DRAIN = 2 * MEMORY_READ + GateInput.LATENCY + MembraneUnit.LATENCY
# issue -> x, y, U read -> SynapseUnit -> write-back
TERMINAL_DRAIN = MEMORY_READ + SynapseUnit.LATENCY
# CTRL0 gate + grow + TD operands | CTRL1 V | CTRL2 delta | CTRL3 ASE | CTRL4 epoch commit, cut
# rules | CTRL5 movement start | CTRL6 motor latch, connect_layer5 (left) | CTRL7 (right)
CONTROL_CYCLES = 8
TICK_OVERHEAD = 1 + L5_DRAIN + NEURON_DRAIN + TERMINAL_DRAIN + CONTROL_CYCLES

# after reset: every memory word rewritten with its initial value, one address per cycle
INIT_CYCLES = max(T.N_TERMINALS, T.N_NEURONS, T.N_L4)

# (n_neurons, n_terminals, n_l5) of the fully grown network (model.grown.grow_fully)
FULL_NETWORK = (T.N_NEURONS, T.N_TERMINALS, T.N_L4)


def cycles_per_tick(n_neurons: int, n_terminals: int, n_l5: int, lanes: int = 1) -> int:
    """Clock cycles from a tick request to its ``done`` strobe.

    n_neurons: live neurons (``n_live``), n_terminals: live terminals (``t_live``), n_l5: layer-4
    neurons connected to layer 5 (``l5_conn``), all at the start of the tick. Only lanes=1 is
    implemented (P lanes would divide each pass's item count, rounded up)."""
    if lanes != 1:
        raise ValueError(f"only the one-lane controller is implemented, not lanes={lanes!r}")
    for name, v, hi in (("n_neurons", n_neurons, T.N_NEURONS),
                        ("n_terminals", n_terminals, T.N_TERMINALS), ("n_l5", n_l5, T.N_L4)):
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
            raise ValueError(f"{name} must be an integer 0-{hi}, not {v!r}")
    if n_neurons < 1 or n_terminals < 1:
        raise ValueError("the neuron and terminal passes need at least one live item "
                         "(layer 1 is always live)")
    return TICK_OVERHEAD + L5_SLOTS * n_l5 + n_neurons + n_terminals


def live_counts(state) -> tuple[int, int, int]:
    """(n_neurons, n_terminals, n_l5) of a golden `model.controller.State`."""
    return int(state.n_live.sum()), int(state.t_live.sum()), int(state.l5_conn.sum())
