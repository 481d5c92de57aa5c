"""A Python reference of the board's side of the link (docs/protocol.md), written from the
protocol's description and `protocol`'s layout, not from the RTL: the request parser
(`ReferenceParser`, what `FrameParser` must do byte for byte), the tick runner's repeat rule
(`ReferenceBoard`) and the responder's bytes (`response_bytes`). CRCs are zlib's.

The parser sees the line as events, as the receiver delivers them: a byte, a framing error
(`ERROR`), or a gap longer than the inter-byte timeout (`GAP`). Used by the differential fuzz
test (`sim.verification.fuzz_link`) against the Verilated `FrameParser`.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

from . import protocol as P

__all__ = ["ERROR", "GAP", "Frame", "ReferenceParser", "ReferenceBoard", "response_bytes"]

ERROR = 256         # a byte whose stop bit was low
GAP = 257           # the line idle for longer than the board's inter-byte timeout


@dataclass(frozen=True)
class Frame(P.RequestFields):
    """An accepted request's fields, as the parser passes them on."""


@dataclass
class ReferenceParser:
    """Hunt for 0xA5; then the next REQUEST_LENGTH - 1 bytes are the request. It is accepted
    if its CRC-32 matches, n_ticks is not 0, flag bit 7 is 0, no distance is above
    ``d_max_mm`` and the board is ready; otherwise ``rejected`` + 1. A framing error or a gap
    inside a request rejects it; outside one, every byte but 0xA5 and every framing error adds
    1 to ``dropped``."""
    d_max_mm: int
    rejected: int = 0
    dropped: int = 0
    accepted: list = field(default_factory=list)
    _body: bytearray | None = None          # None: hunting

    def feed(self, event: int, *, ready: bool = True) -> Frame | None:
        """One event; returns the frame it completed and accepted, if any."""
        if self._body is None:
            if event == P.SYNC_REQUEST:
                self._body = bytearray()
            elif event != GAP:
                self.dropped += 1
            return None
        if event in (ERROR, GAP):
            self._body = None
            self.rejected += 1
            return None
        self._body.append(event)
        if len(self._body) < P.REQUEST_LENGTH - 1:
            return None
        body, self._body = bytes(self._body), None
        frame = self._check(body) if ready else None
        if frame is None:
            self.rejected += 1
        else:
            self.accepted.append(frame)
        return frame

    def _check(self, body: bytes) -> Frame | None:
        fields, crc = body[:-P.CRC_BYTES], body[-P.CRC_BYTES:]
        if zlib.crc32(fields).to_bytes(P.CRC_BYTES, "little") != crc:
            return None
        seq, n_ticks, flags = fields[0], fields[1], fields[2]
        # offsets in the whole request (protocol.DISTANCE_OFFSETS), the sync byte not in body
        dists = [int.from_bytes(body[o - 1:o + 1], "little")
                 for o in (P.DISTANCE_OFFSETS[n] for n in ("d_left", "d_front", "d_right"))]
        if n_ticks == 0 or flags & P.FLAG_RESERVED or max(dists) > self.d_max_mm:
            return None
        return Frame(seq, n_ticks, *dists, closest_sonar=flags & ((1 << P.FLAG_SONAR_BITS) - 1),
                     follow=int(bool(flags & P.FLAG_FOLLOW)), burst=int(bool(flags & P.FLAG_BURST)),
                     vetoed=int(bool(flags & P.FLAG_VETOED)))


class ReferenceBoard:
    """The parser and the tick runner's rule for what an accepted frame does: a frame with the
    last accepted frame's seq runs no tick and gets the stored response again (repeat bit);
    any other runs its ticks, the first of them with the frame's vetoed bit and the others
    without. ``feed`` returns ("run", frame), ("repeat", frame) or None; ``vetoed_ticks`` lists
    the vetoed bit of every tick run so far."""

    def __init__(self, d_max_mm: int):
        self.parser = ReferenceParser(d_max_mm)
        self.last_seq: int | None = None
        self.ticks = 0
        self.vetoed_ticks: list[int] = []

    def feed(self, event: int, *, ready: bool = True):
        frame = self.parser.feed(event, ready=ready)
        if frame is None:
            return None
        if frame.seq == self.last_seq:
            return "repeat", frame
        self.last_seq = frame.seq
        self.ticks += frame.n_ticks
        self.vetoed_ticks += [frame.vetoed] + [0] * (frame.n_ticks - 1)
        return "run", frame


def response_bytes(seq: int, values: dict, *, repeat: bool = False) -> bytes:
    """The response the board sends: 0x5A, seq, then every field of `protocol.RESPONSE_FIELDS`
    little-endian from ``values`` (``status`` without its repeat bit), the CRC-32 of all but
    the sync byte, least significant byte first."""
    body = bytearray([seq])
    for f in P.RESPONSE_FIELDS:
        v = values[f.name] | (P.STATUS_REPEAT if f.name == "status" and repeat else 0)
        body += v.to_bytes(f.size, "little", signed=f.signed)
    return bytes([P.SYNC_RESPONSE]) + bytes(body) + zlib.crc32(body).to_bytes(P.CRC_BYTES,
                                                                              "little")
