"""Request parser: bytes from the receiver in, a checked sensor frame out (docs/protocol.md)."""

from __future__ import annotations

from amaranth import Cat, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from . import protocol as P
from .crc import crc_next

__all__ = ["FrameParser", "COUNTER_BITS"]

COUNTER_BITS = 16          # rejected / dropped counters, wrapping
SONAR_BITS = P.FLAG_SONAR_BITS


class FrameParser(wiring.Component):
    """Hunts for the request sync byte, collects the fields that follow into a buffer, passes
    them and the CRC bytes through a running CRC register, then checks the CRC and every field; only a frame that passes is copied to the outputs
    (``frame_valid``). Anything else is counted and never reaches the outputs.

    Rejected (``rejected`` + 1, back to hunting): a CRC mismatch; a field out of range
    (n_ticks 0, the reserved flag bit 7 set, a distance above d_max_mm); a framing error inside a
    frame; a gap longer than ``timeout`` cycles between two bytes of a frame (a truncated
    frame: the timeout resynchronises); a good frame arriving while ``accept`` is low (the
    previous one is still being run or answered). Dropped (``dropped`` + 1): a byte outside a
    frame that is not the sync byte, or a framing error there.

    Parameters
    ----------
    d_max_mm : int
        Largest distance accepted (the controller's clamp, `FixedParams.d_max_mm`).
    timeout : int
        Longest gap between two bytes of a frame, in clock cycles.

    Members
    -------
    byte, byte_valid, byte_error : In(8), In(1), In(1)
        From `UARTRx` (``data``, ``valid``, ``error``).
    accept : In(1)
        The consumer can take a frame now.
    frame_valid : Out(1)
        One-cycle strobe: the outputs below hold a new checked frame (held until the next one).
    in_frame : Out(1)
        Between a sync byte and the frame's verdict (the bytes go into the frame).
    seq, n_ticks : Out(8), Out(8)
    d_left, d_front, d_right : Out(bits_for(d_max_mm))
    closest_sonar, follow, burst, vetoed : Out(4), Out(1), Out(1), Out(1)
        The flag bits (``vetoed``: the last command was not driven, for the frame's first
        tick, `TickRunner`).
    rejected, dropped : Out(COUNTER_BITS)
    """

    # the register after a frame and its CRC (a class attribute so the proof's tests can make
    # a parser that checks the wrong one, hdl.link.formal)
    _CRC_RESIDUE = P.CRC_RESIDUE

    def __init__(self, *, d_max_mm: int, timeout: int):
        for name, v in (("d_max_mm", d_max_mm), ("timeout", timeout)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, not {v!r}")
        self._d_max_mm = d_max_mm
        self._timeout = timeout
        # the running CRC register (not a port: the proof, hdl.link.formal, reads it)
        self._crc = Signal(P.CRC_BITS, name="crc")
        dist = Signal(range(d_max_mm + 1)).shape().width
        super().__init__({
            "byte": In(8), "byte_valid": In(1), "byte_error": In(1), "accept": In(1),
            "frame_valid": Out(1), "in_frame": Out(1), "seq": Out(8), "n_ticks": Out(8),
            "d_left": Out(dist), "d_front": Out(dist), "d_right": Out(dist),
            "closest_sonar": Out(SONAR_BITS), "follow": Out(1), "burst": Out(1), "vetoed": Out(1),
            "rejected": Out(COUNTER_BITS), "dropped": Out(COUNTER_BITS),
        })

    @property
    def d_max_mm(self) -> int:
        return self._d_max_mm

    @property
    def timeout(self) -> int:
        return self._timeout

    def elaborate(self, platform):
        m = Module()
        n_body = P.REQUEST_LENGTH - 1                       # bytes after the sync byte
        n_fields = P.REQUEST_FIELDS_LENGTH - 1              # of which fields (then the CRC)
        buf = Signal(8 * n_fields)
        idx = Signal(range(n_body + 1))
        crc = self._crc
        timer = Signal(range(self._timeout + 1))

        def byte_at(offset):                                # offset in the whole request
            return buf.word_select(offset - 1, 8)

        def u16_at(offset):
            return Cat(byte_at(offset), byte_at(offset + 1))

        flags = byte_at(3)
        dists = [u16_at(P.DISTANCE_OFFSETS[n]) for n in ("d_left", "d_front", "d_right")]
        fields_ok = Signal()
        m.d.comb += fields_ok.eq((byte_at(2) != 0) & ((flags & P.FLAG_RESERVED) == 0)
                                 & Cat(*[d <= self._d_max_mm for d in dists]).all())
        reject = Signal()
        m.d.sync += self.frame_valid.eq(0)
        with m.If(reject):
            m.d.sync += self.rejected.eq(self.rejected + 1)

        with m.FSM() as fsm:
            m.d.comb += self.in_frame.eq(fsm.ongoing("BODY") | fsm.ongoing("CHECK"))
            with m.State("HUNT"):
                with m.If(self.byte_valid & (self.byte == P.SYNC_REQUEST)):
                    m.d.sync += [idx.eq(0), crc.eq(P.CRC_INIT), timer.eq(self._timeout)]
                    m.next = "BODY"
                with m.Elif(self.byte_valid | self.byte_error):
                    m.d.sync += self.dropped.eq(self.dropped + 1)
            with m.State("BODY"):
                with m.If(self.byte_error | (timer == 0)):
                    m.d.comb += reject.eq(1)
                    m.next = "HUNT"
                with m.Elif(self.byte_valid):
                    m.d.sync += [idx.eq(idx + 1), crc.eq(crc_next(crc, self.byte)),
                                 timer.eq(self._timeout)]
                    with m.If(idx < n_fields):
                        m.d.sync += buf.eq(Cat(buf[8:], self.byte))
                    with m.If(idx == n_body - 1):
                        m.next = "CHECK"
                with m.Else():
                    m.d.sync += timer.eq(timer - 1)
            with m.State("CHECK"):
                with m.If((crc == self._CRC_RESIDUE) & fields_ok & self.accept):
                    m.d.sync += [
                        self.frame_valid.eq(1), self.seq.eq(byte_at(1)), self.n_ticks.eq(byte_at(2)),
                        self.d_left.eq(dists[0]), self.d_front.eq(dists[1]),
                        self.d_right.eq(dists[2]), self.closest_sonar.eq(flags[:SONAR_BITS]),
                        self.follow.eq((flags & P.FLAG_FOLLOW) != 0),
                        self.burst.eq((flags & P.FLAG_BURST) != 0),
                        self.vetoed.eq((flags & P.FLAG_VETOED) != 0),
                    ]
                with m.Else():
                    m.d.comb += reject.eq(1)
                m.next = "HUNT"
        return m
