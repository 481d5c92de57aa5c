"""The boards a bitstream can be built for, and how (amaranth-boards platforms, YoWASP tools)."""

from dataclasses import dataclass

from hdl.contract import ControllerDesign
from hdl.designs import LaneDesign, SequencerDesign
from model.params import DEFAULT

__all__ = ["Board", "BOARDS", "board"]


@dataclass(frozen=True)
class Board:
    """A supported board: its amaranth-boards platform, toolchain options and resource names.

    cells: the nextpnr utilisation entries counted as logic cells, flip-flops, DSPs and block
    RAM (the keys of report.json's "resources"); synth_cells: the yosys cell names of the same
    (prefixes, summed), reported with the device's totals (datasheet) when place and route
    produced no utilisation (the design did not fit); core: the controller on this board
    (`design`: "lanes", the lane controller, or "sequencer", the sequencer for a part too small
    for it, with its data RAM ``ram``); lanes: the lane controller's default P on this board."""
    name: str
    platform_module: str
    platform_class: str
    family: str
    leds: int
    build_options: tuple[tuple[str, str], ...]
    cells: tuple[tuple[str, str], ...]
    synth_cells: tuple[tuple[str, str], ...]
    totals: tuple[tuple[str, int], ...]
    lanes: int = 1
    core: str = "lanes"
    ram: str = "generic"

    def design(self, *, seed: int = 0, lanes: int | None = None) -> ControllerDesign:
        """The board's controller with the default parameters and ``seed``; a lane controller
        on ``lanes`` lanes (default the board's)."""
        if self.core == SequencerDesign.name:
            return SequencerDesign(params=DEFAULT, seed=seed, ram=self.ram)
        return LaneDesign(params=DEFAULT, seed=seed, lanes=self.lanes if lanes is None else lanes)

    def platform(self):
        import importlib
        return getattr(importlib.import_module(self.platform_module), self.platform_class)()


BOARDS = {
    "ulx3s": Board(
        name="ulx3s", platform_module="amaranth_boards.ulx3s",
        platform_class="ULX3S_85F_Platform", family="ecp5", leds=8,
        build_options=(),
        cells=(("logic_cells", "TRELLIS_COMB"), ("flip_flops", "TRELLIS_FF"),
               ("dsp", "MULT18X18D"), ("block_ram", "DP16KD")),
        synth_cells=(("logic_cells", "LUT4"), ("flip_flops", "TRELLIS_FF"),
                     ("dsp", "MULT18X18D"), ("block_ram", "DP16KD")),
        # LFE5U-85F: 83 640 LUT4 (41 820 slices x 2), 156 18x18 multipliers, 208 EBR
        totals=(("logic_cells", 83640), ("flip_flops", 83640), ("dsp", 156),
                ("block_ram", 208)),
        # P = 2: 165 cycles per tick fully grown, 151x real time at 25 MHz (fpga/README.md)
        lanes=2),
    "icebreaker": Board(
        name="icebreaker", platform_module="amaranth_boards.icebreaker",
        platform_class="ICEBreakerPlatform", family="ice40", leds=2,
        build_options=(("synth_opts", "-dsp"),),
        cells=(("logic_cells", "ICESTORM_LC"), ("flip_flops", "ICESTORM_LC"),
               ("dsp", "ICESTORM_DSP"), ("block_ram", "ICESTORM_RAM")),
        synth_cells=(("logic_cells", "SB_LUT4"), ("flip_flops", "SB_DFF"),
                     ("dsp", "SB_MAC16"), ("block_ram", "SB_RAM40_4K")),
        # iCE40UP5K: 5 280 logic cells (LUT4 + FF), 8 SB_MAC16, 30 SB_RAM40_4K (+ 4 SPRAM);
        # the lane controller does not fit it (docs/hardware.md): the sequencer
        totals=(("logic_cells", 5280), ("flip_flops", 5280), ("dsp", 8), ("block_ram", 30)),
        core="sequencer", ram="ice40"),
}


def board(name: str) -> Board:
    try:
        return BOARDS[name]
    except KeyError:
        raise ValueError(f"unknown board {name!r}; known: {sorted(BOARDS)}") from None
