"""The boards a bitstream can be built for, and how (amaranth-boards platforms, YoWASP tools)."""

from dataclasses import dataclass

__all__ = ["Board", "BOARDS", "board"]


@dataclass(frozen=True)
class Board:
    """A supported board: its amaranth-boards platform, toolchain options and resource names.

    cells: the nextpnr utilisation entries counted as logic cells, flip-flops, DSPs and block
    RAM (the keys of report.json's "resources")."""
    name: str
    platform_module: str
    platform_class: str
    family: str
    leds: int
    build_options: tuple[tuple[str, str], ...]
    cells: tuple[tuple[str, str], ...]

    def platform(self):
        import importlib
        return getattr(importlib.import_module(self.platform_module), self.platform_class)()


BOARDS = {
    "ulx3s": Board(
        name="ulx3s", platform_module="amaranth_boards.ulx3s",
        platform_class="ULX3S_85F_Platform", family="ecp5", leds=8,
        build_options=(),
        cells=(("logic_cells", "TRELLIS_COMB"), ("flip_flops", "TRELLIS_FF"),
               ("dsp", "MULT18X18D"), ("block_ram", "DP16KD"))),
    "icebreaker": Board(
        name="icebreaker", platform_module="amaranth_boards.icebreaker",
        platform_class="ICEBreakerPlatform", family="ice40", leds=2,
        build_options=(("synth_opts", "-dsp"),),
        cells=(("logic_cells", "ICESTORM_LC"), ("flip_flops", "ICESTORM_LC"),
               ("dsp", "ICESTORM_DSP"), ("block_ram", "ICESTORM_RAM"))),
}


def board(name: str) -> Board:
    try:
        return BOARDS[name]
    except KeyError:
        raise ValueError(f"unknown board {name!r}; known: {sorted(BOARDS)}") from None
