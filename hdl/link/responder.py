"""Telemetry responder: after a frame's last tick, read the controller's state through its
readback port and send the response of `protocol.RESPONSE_FIELDS` (docs/protocol.md)."""

from __future__ import annotations

from amaranth.lib import enum

from amaranth import Cat, Module, Signal
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from . import protocol as P
from .crc import crc_next
from .parser import COUNTER_BITS

__all__ = ["Responder", "script"]


class Then(enum.Enum, shape=2):
    SEQ = 0         # the sync byte is being sent: the sequence number follows
    NEXT = 1        # the next item, or the CRC after the last one
    DONE = 2        # the CRC is being sent: back to idle


class Op(enum.Enum, shape=3):
    SEND = 0        # send the readback value
    ADD = 1         # add the readback value to the accumulator, send nothing
    ADD_SEND = 2    # add, then send the accumulator and clear it
    STATUS = 3      # send motor | overrun << 3 | (readback bit 0) << 4 | repeat << 5
    REJECTED = 4    # send the parser's rejected counter
    DROPPED = 5     # send the parser's dropped counter


def script(rb_address) -> list[tuple[int, Op, int]]:
    """The responder's program: one (readback address, operation, bytes to send) per readback,
    in response order. ``rb_address(region, index)`` is `hdl.controller.Controller.rb_address`."""
    out = []
    for f in P.RESPONSE_FIELDS:
        if f.source in ("rb", "status"):
            (region, index), = f.items
            out.append((rb_address(region, index), Op.SEND if f.source == "rb" else Op.STATUS,
                        f.size))
        elif f.source == "sum":
            for k, (region, index) in enumerate(f.items):
                last = k == len(f.items) - 1
                out.append((rb_address(region, index), Op.ADD_SEND if last else Op.ADD,
                            f.size if last else 0))
        else:
            out.append((0, Op.REJECTED if f.source == "rejected" else Op.DROPPED, f.size))
    return out


class Responder(wiring.Component):
    """Sends one response per ``start`` strobe: the sync byte, ``seq``, the telemetry, the CRC
    (`protocol.CRC_POLY`, inverted, least significant byte first).

    The program (`script`) is a ROM of readback operations; each takes 1 + 1 + RB_LATENCY + 1
    cycles plus the time to send its bytes, so the response is paced by the UART.

    Parameters
    ----------
    rb_address : callable
        (region, index) -> readback address of the controller.
    rb_addr_bits, rb_data_bits : int
        Widths of the controller's readback port.
    rb_latency : int
        Cycles from ``rb_addr`` to ``rb_data``.

    Members
    -------
    start : In(1)
        Strobe: send a response now (ignored while ``busy``); the controller must stay idle
        (its readback valid) until ``busy`` falls.
    seq : In(8)
        Echoed, sampled with ``start``.
    repeat : In(1)
        Status bit 5 (the response re-sent for a repeated request), sampled with ``start``.
    motor, overrun : In(3), In(1)
        The controller's outputs, for the status byte.
    rejected, dropped : In(COUNTER_BITS)
        The link's counters; must stay constant while ``busy``.
    rb_addr : Out(rb_addr_bits)
    rb_data : In(rb_data_bits)
        The controller's readback port.
    tx_data, tx_valid, tx_ready : Out(8), Out(1), In(1)
        To `UARTTx`.
    busy : Out(1)
        A response is being sent.
    """

    def __init__(self, *, rb_address, rb_addr_bits: int, rb_data_bits: int, rb_latency: int):
        for name, v in (("rb_addr_bits", rb_addr_bits), ("rb_data_bits", rb_data_bits),
                        ("rb_latency", rb_latency)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, not {v!r}")
        self._script = script(rb_address)
        self._rb_latency = rb_latency
        self._rb_data_bits = rb_data_bits
        if max(a for a, _, _ in self._script) >= 1 << rb_addr_bits:
            raise ValueError(f"readback addresses do not fit rb_addr_bits={rb_addr_bits}")
        super().__init__({
            "start": In(1), "seq": In(8), "repeat": In(1), "motor": In(3), "overrun": In(1),
            "rejected": In(COUNTER_BITS), "dropped": In(COUNTER_BITS),
            "rb_addr": Out(rb_addr_bits), "rb_data": In(rb_data_bits),
            "tx_data": Out(8), "tx_valid": Out(1), "tx_ready": In(1), "busy": Out(1),
        })

    @property
    def script(self) -> list[tuple[int, Op, int]]:
        return list(self._script)

    def elaborate(self, platform):
        m = Module()
        n = len(self._script)
        size_bits = max(f.size for f in P.RESPONSE_FIELDS).bit_length()
        item = data.StructLayout({"addr": len(self.rb_addr), "op": Op, "size": size_bits})
        rom = Memory(shape=item, depth=n, init=[{"addr": a, "op": op, "size": s}
                                                for a, op, s in self._script])
        m.submodules.rom = rom
        rd = rom.read_port()
        cur = Signal(item)
        pc = Signal(range(n + 1))     # the next item to fetch
        m.d.comb += rd.addr.eq(pc)
        m.d.comb += self.rb_addr.eq(cur.addr)

        acc_bits = 8 * max(f.size for f in P.RESPONSE_FIELDS if f.source == "sum")
        acc = Signal(acc_bits)
        out_bytes = max(P.CRC_BYTES, *(f.size for f in P.RESPONSE_FIELDS))
        out = Signal(8 * out_bytes)    # bytes still to send, LSB first
        left = Signal(range(out_bytes + 1))
        crc = Signal(P.CRC_BITS)
        crc_on = Signal()
        repeat = Signal()
        wait = Signal(range(self._rb_latency + 2))
        seq = Signal(8)
        then = Signal(Then)            # what follows the bytes being sent

        m.d.comb += self.tx_data.eq(out[:8])
        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.start):
                    m.d.sync += [seq.eq(self.seq), repeat.eq(self.repeat),
                                 out.eq(P.SYNC_RESPONSE), left.eq(1), crc_on.eq(0),
                                 crc.eq(P.CRC_INIT), then.eq(Then.SEQ), pc.eq(0), acc.eq(0)]
                    m.next = "SEND"
            with m.State("SEND"):
                m.d.comb += self.busy.eq(1)
                with m.If(left != 0):
                    m.d.comb += self.tx_valid.eq(1)
                    with m.If(self.tx_ready):
                        m.d.sync += [out.eq(out >> 8), left.eq(left - 1)]
                        with m.If(crc_on):
                            m.d.sync += crc.eq(crc_next(crc, out[:8]))
                with m.Elif(then == Then.SEQ):
                    m.d.sync += [out.eq(seq), left.eq(1), crc_on.eq(1), then.eq(Then.NEXT)]
                with m.Elif(then == Then.NEXT):
                    with m.If(pc == n):
                        m.d.sync += [out.eq(~crc), left.eq(P.CRC_BYTES), crc_on.eq(0),
                                     then.eq(Then.DONE)]
                    with m.Else():
                        m.next = "FETCH"
                with m.Else():
                    m.next = "IDLE"
            with m.State("FETCH"):                          # ROM read of item pc
                m.d.comb += self.busy.eq(1)
                m.next = "ADDR"
            with m.State("ADDR"):
                m.d.comb += self.busy.eq(1)
                m.d.sync += [cur.eq(rd.data), wait.eq(self._rb_latency)]
                m.next = "WAIT"
            with m.State("WAIT"):                           # rb_addr = cur.addr, rb_data settles
                m.d.comb += self.busy.eq(1)
                with m.If(wait != 0):
                    m.d.sync += wait.eq(wait - 1)
                with m.Else():
                    m.next = "USE"
            with m.State("USE"):
                m.d.comb += self.busy.eq(1)
                value = self.rb_data
                m.d.sync += [left.eq(cur.size), pc.eq(pc + 1), then.eq(Then.NEXT)]
                with m.Switch(cur.op):
                    with m.Case(Op.SEND):
                        m.d.sync += out.eq(value[:len(out)])
                    with m.Case(Op.ADD):
                        m.d.sync += acc.eq(acc + value)
                    with m.Case(Op.ADD_SEND):
                        m.d.sync += [out.eq(acc + value), acc.eq(0)]
                    with m.Case(Op.STATUS):
                        m.d.sync += out.eq(Cat(self.motor, self.overrun, value[0], repeat))
                    with m.Case(Op.REJECTED):
                        m.d.sync += out.eq(self.rejected)
                    with m.Case(Op.DROPPED):
                        m.d.sync += out.eq(self.dropped)
                m.next = "SEND"
        return m
