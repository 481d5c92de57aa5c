"""The board's UART protocol, byte by byte (docs/protocol.md), and its host-side codec.

Pure Python: the host (`sim.backends.board`) and the tests encode requests and decode responses
with it, and the RTL (`hdl.link`) is generated from the same tables (``REQUEST_LENGTH``,
``RESPONSE_FIELDS``), so the layout has one source of truth.

Request, host -> board (``REQUEST_LENGTH`` = 14 bytes)::

    0 SYNC_REQUEST 0xA5 | 1 seq | 2 n_ticks 1-255 | 3 flags | 4-5 d_left | 6-7 d_front |
    8-9 d_right (mm, little-endian, 0-d_max_mm) | 10-13 CRC-32 of bytes 1-9

    flags: bits 0-3 closest sonar, bit 4 follow (0 left, 1 right), bit 5 burst (0: one tick per
    real millisecond of the board clock, 1: ticks back to back), bit 6 vetoed (the last command
    was not driven; the board raises it with the frame's first tick only), bit 7 zero.

Response, board -> host (``RESPONSE_LENGTH`` bytes): SYNC_RESPONSE 0x5A, seq echoed, the
telemetry fields of ``RESPONSE_FIELDS`` (little-endian), CRC-32 of every byte after the sync.

CRC-32: the IEEE 802.3 polynomial, reflected (``CRC_POLY`` 0xEDB88320: bit 31-k is the
coefficient of x^k), register preset to all ones, each byte entered LSB first (the order the
UART sends its bits in), the register inverted at the end and sent least significant byte
first: exactly ``zlib.crc32``, which the host uses (`crc32`). Fed through the register from the
preset, a frame followed by its CRC leaves ``CRC_RESIDUE``, which is how the board checks it
(`hdl.link.crc`, generated from ``CRC_POLY``).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

from model import topology as T
from model.frame import Move, SensorFrame, Side

__all__ = ["SYNC_REQUEST", "SYNC_RESPONSE", "REQUEST_LENGTH", "RESPONSE_LENGTH", "CRC_POLY",
           "CRC_BITS", "CRC_BYTES", "CRC_INIT", "CRC_RESIDUE", "Field", "RESPONSE_FIELDS",
           "ProtocolError", "RequestFields", "Request", "Response", "crc32", "pack_request",
           "decode_response", "frame_to_mm", "STATUS_REPEAT"]

SYNC_REQUEST = 0xA5
SYNC_RESPONSE = 0x5A
CRC_POLY = 0xEDB88320            # IEEE 802.3 x^32 + x^26 + ... + 1, reflected (zlib's)
CRC_BITS = 32
CRC_BYTES = CRC_BITS // 8
CRC_INIT = (1 << CRC_BITS) - 1   # register preset; also the final inversion
REQUEST_FIELDS_LENGTH = 10       # sync, seq, n_ticks, flags, three distances: bytes 0-9
REQUEST_LENGTH = REQUEST_FIELDS_LENGTH + CRC_BYTES
N_TICKS_MAX = 255
FLAG_SONAR_BITS = 4
FLAG_FOLLOW = 1 << 4
FLAG_BURST = 1 << 5
FLAG_VETOED = 1 << 6
FLAG_RESERVED = 0x80
DISTANCE_OFFSETS = {"d_left": 4, "d_front": 6, "d_right": 8}
STATUS_MOTOR = 0x07
STATUS_OVERRUN = 1 << 3
STATUS_EPISODE = 1 << 4
STATUS_REPEAT = 1 << 5           # the stored response of the last accepted request, re-sent
STATUS_RESERVED = 0xC0

_L4_PER_SIDE = T.N_L4 // 2          # layer-4 neurons 0-17 left cluster, 18-35 right
_CLUSTERS = T.N_CLUSTERS
_MOVES = len(T.L5_NAMES)


@dataclass(frozen=True)
class Field:
    """One telemetry field of the response.

    source: "status" (motor bits 0-2, overrun bit 3, TD episode running bit 4, repeat bit 5),
    "rb" (the
    controller's readback of ``items``: one (region, index)), "sum" (the sum of the readbacks of
    ``items``), "rejected" / "dropped" (the link's counters, wrapping at 2^16)."""
    name: str
    size: int
    source: str
    items: tuple[tuple[str, int], ...] = ()
    signed: bool = False


def _sum(name, size, region, indices):
    return Field(name, size, "sum", tuple((region, i) for i in indices))


def _epoch_items():
    # the (L4 neuron, movement) arrays are indexed j << 2 | m in the readback space
    return tuple(("epoch", j << 2 | m) for j in range(2 * _L4_PER_SIDE) for m in range(_MOVES))


RESPONSE_FIELDS = (
    Field("status", 1, "status", (("ep", 0),)),
    Field("clock", 4, "rb", (("clock", 0),)),
    *(Field(f"active_{c}", 1, "rb", (("active", c),), signed=True) for c in range(_CLUSTERS)),
    Field("l2_left", 1, "rb", (("cnt2", 0),)), Field("l2_right", 1, "rb", (("cnt2", 1),)),
    Field("l3_left", 1, "rb", (("cnt3", 0),)), Field("l3_right", 1, "rb", (("cnt3", 1),)),
    _sum("l5_left", 1, "l5_conn", range(_L4_PER_SIDE)),
    _sum("l5_right", 1, "l5_conn", range(_L4_PER_SIDE, 2 * _L4_PER_SIDE)),
    _sum("complete_left", 1, "complete", range(_L4_PER_SIDE)),
    _sum("complete_right", 1, "complete", range(_L4_PER_SIDE, 2 * _L4_PER_SIDE)),
    Field("td_epochs", 2, "sum", _epoch_items()),
    Field("rejected", 2, "rejected"),
    Field("dropped", 2, "dropped"),
)
RESPONSE_LENGTH = 2 + sum(f.size for f in RESPONSE_FIELDS) + CRC_BYTES


class ProtocolError(ValueError):
    """A response that cannot be decoded (wrong length, sync, CRC or sequence number)."""


def crc32(data: bytes | bytearray) -> int:
    """The frames' CRC-32 of ``data``: ``zlib.crc32``."""
    return zlib.crc32(bytes(data))


def crc_bytes(data: bytes | bytearray) -> bytes:
    """``data``'s CRC as it follows the data on the line (least significant byte first)."""
    return crc32(data).to_bytes(CRC_BYTES, "little")


def check_crc(frame: bytes | bytearray) -> bool:
    """A frame without its sync byte, its CRC last: does the CRC match?"""
    frame = bytes(frame)
    return len(frame) >= CRC_BYTES and crc_bytes(frame[:-CRC_BYTES]) == frame[-CRC_BYTES:]


# the register (preset CRC_INIT, no final inversion) after any data followed by its CRC
CRC_RESIDUE = crc32(crc_bytes(b"")) ^ CRC_INIT


def _uint(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer {lo}-{hi}, not {value!r}")
    return value


def pack_request(seq: int, n_ticks: int, flags: int, d_left: int, d_front: int, d_right: int
                 ) -> bytes:
    """The ``REQUEST_LENGTH`` request bytes with a correct CRC, fields checked only for their byte widths (the
    tests use it to send frames the board must reject as malformed)."""
    body = bytes([_uint("seq", seq, 0, 255), _uint("n_ticks", n_ticks, 0, 255),
                  _uint("flags", flags, 0, 255)])
    for name, d in (("d_left", d_left), ("d_front", d_front), ("d_right", d_right)):
        body += _uint(name, d, 0, 0xFFFF).to_bytes(2, "little")
    return bytes([SYNC_REQUEST]) + body + crc_bytes(body)


def frame_to_mm(frame: SensorFrame, d_max_mm: int) -> tuple[int, int, int]:
    """Distances as the hardware takes them: whole mm, rounded, clamped to d_max_mm (exactly
    `model.controller.GoldenController.encode`)."""
    return tuple(min(int(round(d * 1000.0)), d_max_mm)
                 for d in (frame.d_left, frame.d_front, frame.d_right))


@dataclass(frozen=True)
class RequestFields:
    """The values a request carries, in the order of its fields: what the host sends
    (`Request`) and what the board's parser passes on (`hdl.link.reference.Frame`). follow is
    the side bit (0 left, 1 right), burst the burst bit, vetoed the vetoed bit."""
    seq: int
    n_ticks: int
    d_left: int
    d_front: int
    d_right: int
    closest_sonar: int
    follow: int
    burst: int
    vetoed: int


@dataclass(frozen=True)
class Request(RequestFields):
    """One sensor frame for the board, validated at construction (errors name the value).

    ``vetoed`` is the frame's (`SensorFrame.vetoed`): it concerns the frame's first tick, so a
    frame sent as several requests carries it in the first only (`sim.backends.board`)."""
    follow: Side
    burst: bool
    vetoed: bool
    d_max_mm: int

    def __post_init__(self):
        _uint("d_max_mm", self.d_max_mm, 0, 0xFFFF)
        _uint("seq", self.seq, 0, 255)
        _uint("n_ticks", self.n_ticks, 1, N_TICKS_MAX)
        for name in DISTANCE_OFFSETS:
            _uint(f"{name} (mm)", getattr(self, name), 0, self.d_max_mm)
        _uint("closest_sonar", self.closest_sonar, 0, (1 << FLAG_SONAR_BITS) - 1)
        object.__setattr__(self, "follow", Side.parse(self.follow))
        for name in ("burst", "vetoed"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, not {getattr(self, name)!r}")

    @classmethod
    def from_frame(cls, frame: SensorFrame, *, seq: int, n_ticks: int, burst: bool,
                   d_max_mm: int) -> "Request":
        """The request for ``n_ticks`` ticks of ``frame``, its vetoed included."""
        if not isinstance(frame, SensorFrame):
            raise TypeError(f"frame must be a SensorFrame, not {frame!r}")
        dl, df, dr = frame_to_mm(frame, d_max_mm)
        return cls(seq=seq, n_ticks=n_ticks, d_left=dl, d_front=df, d_right=dr,
                   closest_sonar=frame.closest_sonar, follow=frame.follow, burst=burst,
                   vetoed=frame.vetoed, d_max_mm=d_max_mm)

    @property
    def flags(self) -> int:
        return (self.closest_sonar | (FLAG_FOLLOW if self.follow == Side.RIGHT else 0)
                | (FLAG_BURST if self.burst else 0) | (FLAG_VETOED if self.vetoed else 0))

    def encode(self) -> bytes:
        return pack_request(self.seq, self.n_ticks, self.flags, self.d_left, self.d_front,
                            self.d_right)


@dataclass(frozen=True)
class Response:
    """A decoded response: the motor command after the frame's last tick and the telemetry."""
    seq: int
    motor: Move
    overrun: bool
    episode: bool
    repeat: bool
    fields: dict

    @property
    def clock(self) -> int:
        return self.fields["clock"]

    @property
    def active(self) -> tuple[int, ...]:
        return tuple(self.fields[f"active_{c}"] for c in range(_CLUSTERS))

    @property
    def rejected(self) -> int:
        return self.fields["rejected"]

    @property
    def dropped(self) -> int:
        return self.fields["dropped"]


def decode_response(data: bytes | bytearray, *, seq: int | None = None) -> Response:
    """Decode ``RESPONSE_LENGTH`` bytes; ProtocolError names what is wrong. With ``seq``, the
    echoed sequence number must equal it."""
    data = bytes(data)
    if len(data) != RESPONSE_LENGTH:
        raise ProtocolError(f"a response is {RESPONSE_LENGTH} bytes, got {len(data)}: "
                            f"{data.hex()}")
    if data[0] != SYNC_RESPONSE:
        raise ProtocolError(f"response sync byte must be 0x{SYNC_RESPONSE:02X}, "
                            f"got 0x{data[0]:02X}")
    if not check_crc(data[1:]):
        raise ProtocolError(f"response CRC {data[-CRC_BYTES:].hex()} does not match its bytes "
                            f"(expected {crc_bytes(data[1:-CRC_BYTES]).hex()}): {data.hex()}")
    if seq is not None and data[1] != seq:
        raise ProtocolError(f"response to seq {data[1]}, expected {seq}")
    fields, pos = {}, 2
    for f in RESPONSE_FIELDS:
        fields[f.name] = int.from_bytes(data[pos:pos + f.size], "little", signed=f.signed)
        pos += f.size
    status = fields["status"]
    if status & STATUS_RESERVED:
        raise ProtocolError(f"response status 0x{status:02X} has reserved bits set")
    return Response(seq=data[1], motor=Move(status & STATUS_MOTOR),
                    overrun=bool(status & STATUS_OVERRUN), episode=bool(status & STATUS_EPISODE),
                    repeat=bool(status & STATUS_REPEAT), fields=fields)
