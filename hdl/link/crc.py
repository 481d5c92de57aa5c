"""CRC-8 of `protocol` (polynomial 0x07, MSB first) as combinational logic."""

from __future__ import annotations

from amaranth import Mux, Value

from .protocol import CRC_POLY

__all__ = ["crc8_next"]


def crc8_next(crc: Value, byte: Value) -> Value:
    """The CRC register after one more byte (`protocol.crc8` of one byte from ``crc``),
    combinational: eight shift-and-conditional-XOR steps."""
    c = (crc ^ byte)[:8]
    for _ in range(8):
        shifted = (c << 1)[:8]
        c = Mux(c[7], shifted ^ CRC_POLY, shifted)
    return c
