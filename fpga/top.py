"""`BoardTop`: `hdl.link.BoardLink` on a board's clock, UART and LEDs."""

from amaranth import ClockDomain, ClockSignal, DomainRenamer, Elaboratable, Module, Signal

from hdl.contract import ControllerDesign
from hdl.link import BoardLink

__all__ = ["BoardTop", "POR_CYCLES"]

POR_CYCLES = 15


class BoardTop(Elaboratable):
    """The controller and its UART link on the board's default clock (no PLL: the controller
    meets timing at the oscillator frequency, see report.json), the FTDI UART, and LEDs:
    0-2 the motor command (forward, left, right), 3 the controller's overrun flag, 4 any frame
    rejected (boards with fewer LEDs show the first ones).

    Parameters
    ----------
    board : fpga.boards.Board
    design : hdl.contract.ControllerDesign
        The controller (`fpga.boards.Board.design`).
    baud : int
    """

    def __init__(self, *, board, design: ControllerDesign, baud: int = 115200):
        if not isinstance(design, ControllerDesign):
            raise TypeError(f"design must be an hdl.contract.ControllerDesign, not {design!r}")
        self.board = board
        self.design = design
        self.baud = baud

    def elaborate(self, platform):
        m = Module()
        clk_hz = int(platform.default_clk_frequency)
        # the platform's "sync" domain may be reset-less (ECP5): the link runs in "board", on
        # the same clock, held in reset for POR_CYCLES after configuration
        m.domains.board = board = ClockDomain("board")
        por = Signal(range(POR_CYCLES + 1), init=POR_CYCLES)
        with m.If(por != 0):
            m.d.sync += por.eq(por - 1)
        m.d.comb += [board.clk.eq(ClockSignal("sync")), board.rst.eq(por != 0)]
        link = BoardLink(design=self.design, clk_hz=clk_hz, baud=self.baud)
        m.submodules.link = DomainRenamer("board")(link)
        uart = platform.request("uart", 0)
        m.d.comb += [link.rx.eq(uart.rx.i), uart.tx.o.eq(link.tx)]
        shown = [link.motor[0], link.motor[1], link.motor[2], link.overrun,
                 link.rejected.any()]
        for i, value in enumerate(shown[:self.board.leds]):
            m.d.comb += platform.request("led", i).o.eq(value)
        return m
