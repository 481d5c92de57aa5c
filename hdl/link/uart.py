"""8N1 UART receiver and transmitter with a whole-cycle bit period (``divisor`` clock cycles)."""


from amaranth import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

__all__ = ["UARTRx", "UARTTx", "divisor_for"]


def divisor_for(clk_hz: int, baud: int) -> int:
    """Clock cycles per bit, rounded; refuses a rate off by more than 2 % (8N1 tolerates about
    4 % between the two ends together)."""
    for name, v in (("clk_hz", clk_hz), ("baud", baud)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, not {v!r}")
    div = round(clk_hz / baud)
    if div < 4 or abs(clk_hz / div - baud) > 0.02 * baud:
        raise ValueError(f"baud={baud} is not reachable from clk_hz={clk_hz} within 2 % "
                         f"(divisor {div})")
    return div


class BitTimedComponent(wiring.Component):
    """What the receiver and the transmitter share: a bit period of whole clock cycles.

    Parameters
    ----------
    divisor : int
        Clock cycles per bit, an integer of at least 4.
    """

    def __init__(self, *, divisor: int):
        if isinstance(divisor, bool) or not isinstance(divisor, int) or divisor < 4:
            raise ValueError(f"divisor must be an integer >= 4 clock cycles per bit, "
                             f"not {divisor!r}")
        self._divisor = divisor
        super().__init__()

    @property
    def divisor(self) -> int:
        return self._divisor


class UARTRx(BitTimedComponent):
    """8N1 receiver: start bit found on a falling edge and checked at mid-bit, then each data bit
    sampled at its middle (LSB first), the stop bit checked at its middle. Parameters: those of
    `BitTimedComponent`.

    Members
    -------
    rx : In(1)
        The line (idle high); synchronised by two flip-flops inside.
    data : Out(8)
        The last byte received, valid in the cycle of ``valid``.
    valid : Out(1)
        One-cycle strobe: a byte with a good stop bit.
    error : Out(1)
        One-cycle strobe: a byte whose stop bit was low (framing error, break); the receiver then
        waits for the line to go high before looking for the next start bit.
    """

    rx: In(1, init=1)
    data: Out(8)
    valid: Out(1)
    error: Out(1)

    def elaborate(self, platform):
        m = Module()
        div = self._divisor
        meta = Signal(init=1)
        line = Signal(init=1)
        m.d.sync += [meta.eq(self.rx), line.eq(meta)]
        timer = Signal(range(div))
        bit = Signal(range(8))
        shift = Signal(8)
        m.d.sync += [self.valid.eq(0), self.error.eq(0)]
        m.d.comb += self.data.eq(shift)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(~line):
                    m.d.sync += timer.eq(div // 2 - 1)
                    m.next = "START"
            with m.State("START"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Elif(line):
                    m.next = "IDLE"              # a glitch, not a start bit
                with m.Else():
                    m.d.sync += [timer.eq(div - 1), bit.eq(0)]
                    m.next = "DATA"
            with m.State("DATA"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.sync += [shift.eq((shift >> 1) | (line << 7)), timer.eq(div - 1),
                                 bit.eq(bit + 1)]
                    with m.If(bit == 7):
                        m.next = "STOP"
            with m.State("STOP"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Elif(line):
                    m.d.sync += self.valid.eq(1)
                    m.next = "IDLE"
                with m.Else():
                    m.d.sync += self.error.eq(1)
                    m.next = "BREAK"
            with m.State("BREAK"):
                with m.If(line):
                    m.next = "IDLE"
        return m


class UARTTx(BitTimedComponent):
    """8N1 transmitter. Parameters: those of `BitTimedComponent`.

    Members
    -------
    data : In(8)
        The byte to send, taken in a cycle with ``valid`` and ``ready`` high.
    valid : In(1)
        A byte is offered.
    ready : Out(1)
        The transmitter is idle (the line is high); low from the cycle after a byte is taken
        until its stop bit has been sent.
    tx : Out(1)
        The line, idle high.
    """

    data: In(8)
    valid: In(1)
    ready: Out(1)
    tx: Out(1, init=1)

    def elaborate(self, platform):
        m = Module()
        div = self._divisor
        shift = Signal(10, init=0x3FF)        # stop bit, data LSB first, start bit (sent first)
        left = Signal(range(11))              # bits still to send
        timer = Signal(range(div))
        m.d.comb += [self.ready.eq(left == 0), self.tx.eq(shift[0])]
        with m.If(left == 0):
            with m.If(self.valid):
                m.d.sync += [shift.eq((1 << 9) | (self.data << 1)), left.eq(10),
                             timer.eq(div - 1)]
        with m.Elif(timer != 0):
            m.d.sync += timer.eq(timer - 1)
        with m.Else():
            m.d.sync += [shift.eq((shift >> 1) | (1 << 9)), left.eq(left - 1), timer.eq(div - 1)]
        return m
