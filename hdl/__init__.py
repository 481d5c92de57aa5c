"""Amaranth RTL of the controller, block by block; `model.golden` is its bit-exact specification.

Every width and constant is generated from `model.fixed.FixedParams` (derived from
`model.params`), never typed. See docs/hardware.md for formats, signatures and latencies."""

from .neuron import GateInput, Layer5Input, MembraneUnit
from .receptors import ReceptorBank
from .synapse import SynapseUnit

__all__ = ["SynapseUnit", "MembraneUnit", "GateInput", "Layer5Input", "ReceptorBank"]
