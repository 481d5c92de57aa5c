"""The controller contract: what both controllers implement, so that the UART link, the
Verilator harness and the board builds serve either (`hdl.designs` names one and builds it).

The two controllers are the lane controller (`hdl.controller.Controller`) and the sequencer
(`hdl.seq.SequencerController`). Each is a `wiring.Component` whose signature is `signature`:

* ports: the frame (``d_left``, ``d_front``, ``d_right`` in whole mm, ``closest_sonar``,
  ``follow``, ``vetoed``: the last command was not driven, `model.frame.SensorFrame`; a host
  raises it with the first tick of a frame only), sampled with a ``tick`` request in a cycle
  where ``busy`` is low; ``busy``,
  ``done`` (a one-cycle strobe: the tick is committed), ``overrun`` (sticky: a request while
  busy) and ``motor`` (the last tick's command, bit 0 forward, 1 left, 2 right);
* readback: the golden state variable at ``rb_addr`` = ``rb_address(name, index)`` (the name
  and index of `hdl.controller.REGIONS`, the same on both) is on ``rb_data`` `RB_LATENCY`
  cycles later, two's complement for the signed regions, while ``busy`` is low;
* cycle accounting: a tick takes `ControllerDesign.cycles_per_tick` cycles from the request
  cycle to the ``done`` cycle, both counted, a function of the live network at its start.

`ControllerDesign` is what a design (`hdl.designs.LaneDesign`, `hdl.designs.SequencerDesign`:
which controller, its parameters, seed and structure) answers without elaborating the
controller: its port widths (the distances' and the readback port's are each design's, from its
parameters; everything else is the same on both), the readback address map, the cycle
accounting, and the Component itself (`build`), which is what the link, the Verilator harness
and the board builds take.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property

from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import FixedParams, derive
from model.frame import N_SONARS
from model.params import ControllerParams

from . import schedule
from .consts import bits_for

__all__ = ["signature", "ControllerDesign", "FRAME_PORTS", "MOTOR_BITS", "SONAR_BITS",
           "RB_LATENCY"]

FRAME_PORTS = ("d_left", "d_front", "d_right", "closest_sonar", "follow", "vetoed")
SONAR_BITS = bits_for(N_SONARS - 1)
MOTOR_BITS = len(T.L5_NAMES)          # forward, left, right
RB_LATENCY = 2                        # rb_addr to rb_data, cycles


def _width(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, not {value!r}")
    return value


def signature(*, distance_bits: int, rb_addr_bits: int, rb_data_bits: int) -> wiring.Signature:
    """The controller's ports (see the module docstring), the distances ``distance_bits``
    wide, the readback address and word ``rb_addr_bits`` and ``rb_data_bits``."""
    d = _width("distance_bits", distance_bits)
    return wiring.Signature({
        "tick": In(1),
        "d_left": In(d), "d_front": In(d), "d_right": In(d),
        "closest_sonar": In(SONAR_BITS), "follow": In(1), "vetoed": In(1),
        "busy": Out(1), "done": Out(1), "overrun": Out(1), "motor": Out(MOTOR_BITS),
        "rb_addr": In(_width("rb_addr_bits", rb_addr_bits)),
        "rb_data": Out(_width("rb_data_bits", rb_data_bits)),
    })


class ControllerDesign(ABC):
    """A controller and its parameters: ``params``, ``seed`` (the controller seed, as
    `GoldenController(seed=)`), ``name`` ("lanes" or "sequencer"), and the members below."""

    name: str
    params: ControllerParams
    seed: int

    @cached_property
    def fixed(self) -> FixedParams:
        return derive(self.params)

    @abstractmethod
    def build(self) -> wiring.Component:
        """The controller's Component, of `signature` (a new one on every call)."""

    @property
    @abstractmethod
    def tag(self) -> str:
        """A short name of the design and its structure, for build directories."""

    @property
    @abstractmethod
    def distance_bits(self) -> int:
        """The width of ``d_left``, ``d_front``, ``d_right``."""

    @property
    @abstractmethod
    def rb_addr_bits(self) -> int:
        ...

    @property
    @abstractmethod
    def rb_data_bits(self) -> int:
        ...

    @property
    def signature(self) -> wiring.Signature:
        """The controller's ports: `signature` at this design's widths."""
        return signature(distance_bits=self.distance_bits, rb_addr_bits=self.rb_addr_bits,
                         rb_data_bits=self.rb_data_bits)

    @property
    def rb_latency(self) -> int:
        return RB_LATENCY

    @abstractmethod
    def rb_address(self, name: str, index: int) -> int:
        """The ``rb_addr`` of state variable ``name`` at readback index ``index``
        (`hdl.controller.REGIONS`' names and indices)."""

    @abstractmethod
    def cycles_per_tick(self, n_neurons: int, n_terminals: int, n_l5: int) -> int:
        """Request cycle to ``done`` cycle of a tick that starts with these live neurons,
        terminals and layer-4 neurons connected to layer 5 (`hdl.schedule.live_counts`)."""

    @property
    def max_cycles_per_tick(self) -> int:
        """`cycles_per_tick` of the fully grown network: no tick takes longer."""
        return self.cycles_per_tick(*schedule.FULL_NETWORK)
