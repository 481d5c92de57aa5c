"""`BoardLink`: the controller behind the UART link, everything a board needs but its pins."""


from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from ..contract import ControllerDesign
from .parser import COUNTER_BITS, FrameParser
from .responder import Responder
from .runner import FRAME_FIELDS, TickRunner
from .uart import UARTRx, UARTTx, divisor_for

__all__ = ["BoardLink", "TICK_HZ"]

TICK_HZ = 1000          # one controller tick per millisecond of model time


class BoardLink(wiring.Component):
    """UART receiver -> `FrameParser` -> `TickRunner` -> `Controller` -> `Responder` -> UART
    transmitter (docs/protocol.md).

    For each checked frame the runner holds the frame at the controller's inputs and requests
    ``n_ticks`` ticks: in real-time mode one at each strobe of a free-running millisecond timer
    (``clk_hz / 1000`` cycles; a strobe while the controller is still busy is requested anyway
    and sets the controller's sticky ``overrun``), in burst mode each as soon as the previous one
    is done. After the last tick the responder reads the telemetry through the readback port
    and sends the response; frames completed before it has finished are rejected. A frame with
    the last accepted frame's seq runs no tick: its response is sent again.

    Parameters
    ----------
    design : hdl.contract.ControllerDesign
        The controller (`hdl.designs.LaneDesign`, or `hdl.designs.SequencerDesign` for small
        parts), its parameters and seed.
    clk_hz : int
        Clock frequency; a multiple of 1000 (the millisecond timer).
    baud : int
        UART rate (8N1).
    timeout_ms : int
        Longest gap between two bytes of a request before it is dropped as truncated.

    Members
    -------
    rx : In(1)
        UART line from the host.
    tx : Out(1)
        UART line to the host.
    motor, overrun : Out(3), Out(1)
        The controller's outputs (for LEDs).
    rejected : Out(COUNTER_BITS)
        The parser's rejected-frame counter (for LEDs).
    """

    rx: In(1, init=1)
    tx: Out(1, init=1)
    motor: Out(3)
    overrun: Out(1)
    rejected: Out(COUNTER_BITS)

    def __init__(self, *, design: ControllerDesign, clk_hz: int, baud: int = 115200,
                 timeout_ms: int = 2):
        if not isinstance(design, ControllerDesign):
            raise TypeError(f"design must be an hdl.contract.ControllerDesign, not {design!r}")
        if isinstance(clk_hz, bool) or not isinstance(clk_hz, int) or clk_hz < TICK_HZ \
                or clk_hz % TICK_HZ:
            raise ValueError(f"clk_hz must be a positive multiple of {TICK_HZ}, not {clk_hz!r}")
        if isinstance(timeout_ms, bool) or not isinstance(timeout_ms, int) or timeout_ms < 1:
            raise ValueError(f"timeout_ms must be a positive integer, not {timeout_ms!r}")
        self._divisor = divisor_for(clk_hz, baud)
        self._design = design
        self._clk_hz, self._baud, self._timeout_ms = clk_hz, baud, timeout_ms
        self._controller = design.build()
        super().__init__()

    @property
    def clk_hz(self) -> int:
        return self._clk_hz

    @property
    def baud(self) -> int:
        return self._baud

    @property
    def divisor(self) -> int:
        return self._divisor

    @property
    def cycles_per_ms(self) -> int:
        return self._clk_hz // TICK_HZ

    @property
    def design(self) -> ControllerDesign:
        return self._design

    @property
    def controller(self) -> wiring.Component:
        return self._controller

    def elaborate(self, platform):
        m = Module()
        ctl = self._controller
        m.submodules.controller = ctl
        m.submodules.urx = urx = UARTRx(divisor=self._divisor)
        m.submodules.utx = utx = UARTTx(divisor=self._divisor)
        m.submodules.parser = parser = FrameParser(
            d_max_mm=self._design.fixed.d_max_mm, timeout=self._timeout_ms * self.cycles_per_ms)
        m.submodules.responder = resp = Responder(
            rb_address=self._design.rb_address, rb_addr_bits=self._design.rb_addr_bits,
            rb_data_bits=self._design.rb_data_bits, rb_latency=self._design.rb_latency)

        m.d.comb += [urx.rx.eq(self.rx), self.tx.eq(utx.tx),
                     parser.byte.eq(urx.data), parser.byte_valid.eq(urx.valid),
                     parser.byte_error.eq(urx.error),
                     utx.data.eq(resp.tx_data), utx.valid.eq(resp.tx_valid),
                     resp.tx_ready.eq(utx.ready),
                     ctl.rb_addr.eq(resp.rb_addr), resp.rb_data.eq(ctl.rb_data),
                     resp.motor.eq(ctl.motor), resp.overrun.eq(ctl.overrun),
                     self.motor.eq(ctl.motor), self.overrun.eq(ctl.overrun),
                     self.rejected.eq(parser.rejected)]

        # the millisecond timer: free-running, a strobe every clk_hz / 1000 cycles
        ms = Signal(range(self.cycles_per_ms))
        ms_strobe = Signal()
        m.d.comb += ms_strobe.eq(ms == 0)
        with m.If(ms_strobe):
            m.d.sync += ms.eq(self.cycles_per_ms - 1)
        with m.Else():
            m.d.sync += ms.eq(ms - 1)

        m.submodules.runner = runner = TickRunner(dist_bits=len(parser.d_left))
        m.d.comb += [getattr(runner, name).eq(getattr(parser, name))
                     for name in ("frame_valid", "seq", "n_ticks", "burst", *FRAME_FIELDS,
                                  "rejected", "dropped")]
        m.d.comb += [parser.accept.eq(runner.accept), runner.ms_strobe.eq(ms_strobe),
                     ctl.tick.eq(runner.tick), runner.busy.eq(ctl.busy),
                     *[getattr(ctl, name).eq(getattr(runner, f"hold_{name}"))
                       for name in FRAME_FIELDS],
                     resp.start.eq(runner.resp_start), resp.seq.eq(runner.resp_seq),
                     resp.repeat.eq(runner.resp_repeat), resp.rejected.eq(runner.resp_rejected),
                     resp.dropped.eq(runner.resp_dropped), runner.resp_busy.eq(resp.busy)]
        return m
