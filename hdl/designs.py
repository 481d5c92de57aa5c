"""Which controller: `LaneDesign` (the lane controller, `hdl.controller.Controller`) or
`SequencerDesign` (`hdl.seq.SequencerController`), with its parameters. A design builds its
`wiring.Component` and answers what the contract (`hdl.contract`) leaves to it without
elaborating it: the port widths, the readback address map and the cycle accounting. The UART
link (`hdl.link.BoardLink`), the Verilator harness (`hdl.verilated`), the board builds and the
simulator's backends take a design, never a name of one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from model.params import DEFAULT, ControllerParams

from . import schedule
from .consts import bits_for
from .contract import ControllerDesign
from .controller import INDEX_BITS, REGION_BITS, Controller
from .seq import isa
from .seq.controller import SequencerController, rb_address, tick_cycles
from .seq.core import FRAME_WIDTHS, RAM_KINDS
from .seq.program import build

__all__ = ["LaneDesign", "SequencerDesign"]


def _check_common(params, seed):
    if not isinstance(params, ControllerParams):
        raise TypeError(f"params must be a model.params.ControllerParams, not {params!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")


@dataclass(frozen=True, eq=True)
class LaneDesign(ControllerDesign):
    """The lane controller (`hdl.controller.Controller`) on ``lanes`` lanes, its tick counter
    ``clock_bits`` wide."""

    params: ControllerParams = field(default=DEFAULT, repr=False)
    seed: int = 0
    lanes: int = 1
    clock_bits: int = 32

    name = "lanes"

    def __post_init__(self):
        _check_common(self.params, self.seed)
        schedule.check_lanes(self.lanes)
        if isinstance(self.clock_bits, bool) or not isinstance(self.clock_bits, int) \
                or self.clock_bits < 1:
            raise ValueError(f"clock_bits must be a positive integer, not {self.clock_bits!r}")

    def build(self) -> Controller:
        return Controller(fixed=self.fixed, seed=self.seed, clock_bits=self.clock_bits,
                          lanes=self.lanes)

    @property
    def tag(self) -> str:
        return f"p{self.lanes}"

    @property
    def distance_bits(self) -> int:
        return bits_for(self.fixed.d_max_mm)

    @property
    def rb_addr_bits(self) -> int:
        return REGION_BITS + INDEX_BITS

    @cached_property
    def rb_data_bits(self) -> int:
        return Controller.readback_width(self.fixed, self.clock_bits)

    def rb_address(self, name: str, index: int) -> int:
        return Controller.rb_address(name, index)

    def cycles_per_tick(self, n_neurons: int, n_terminals: int, n_l5: int) -> int:
        return schedule.cycles_per_tick(n_neurons, n_terminals, n_l5, lanes=self.lanes)


@dataclass(frozen=True, eq=True)
class SequencerDesign(ControllerDesign):
    """The sequencer (`hdl.seq.SequencerController`), its data RAM ``ram`` ("generic" or the
    iCE40UP5K's "ice40" SPRAM)."""

    params: ControllerParams = field(default=DEFAULT, repr=False)
    seed: int = 0
    ram: str = "generic"

    name = "sequencer"

    def __post_init__(self):
        _check_common(self.params, self.seed)
        if self.ram not in RAM_KINDS:
            raise ValueError(f"ram must be one of {RAM_KINDS}, not {self.ram!r}")

    def build(self) -> SequencerController:
        return SequencerController(fixed=self.fixed, seed=self.seed, ram=self.ram)

    @property
    def tag(self) -> str:
        return "seq"

    @property
    def distance_bits(self) -> int:
        return FRAME_WIDTHS["d_left"]

    @property
    def rb_addr_bits(self) -> int:
        return isa.ADDR_BITS

    @property
    def rb_data_bits(self) -> int:
        return isa.WORD

    @cached_property
    def _program(self):
        """(program, layout) of `hdl.seq.program.build`."""
        return build(fixed=self.fixed, seed=self.seed)

    def rb_address(self, name: str, index: int) -> int:
        return rb_address(self._program[1], name, index)

    def cycles_per_tick(self, n_neurons: int, n_terminals: int, n_l5: int) -> int:
        """The same for every tick (the program's slots): the counts are not used."""
        return tick_cycles(self._program[0])
