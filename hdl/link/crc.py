"""The frames' CRC (`protocol.CRC_POLY`: reflected, one byte entered LSB first per step) as
combinational logic, generated from the polynomial."""

from __future__ import annotations

from functools import reduce

from amaranth import Cat, Value

from .protocol import CRC_BITS, CRC_POLY

__all__ = ["crc_next", "crc_taps"]


def crc_taps(poly: int = CRC_POLY, width: int = CRC_BITS) -> list[int]:
    """For each bit of the next register, the mask of the bits of ``register ^ byte`` (the byte
    in the low 8 bits) XORed into it.

    One input bit is one step of the reflected register: shift right, XOR the polynomial in if
    the bit shifted out is 1. The eight steps of a byte are linear over GF(2), so they are run
    here on masks (bit j of a mask: input bit j contributes) and each output bit is one XOR
    tree; built as nested `Mux` steps, each step would use the previous one several times and
    the netlist would grow exponentially with the steps."""
    c = [1 << i for i in range(width)]              # c[i]: what register bit i holds
    for _ in range(8):
        out = c[0]                                  # the bit shifted out
        c = [(c[i + 1] if i + 1 < width else 0) ^ (out if poly >> i & 1 else 0)
             for i in range(width)]
    return c


_TAPS = crc_taps()


def crc_next(crc: Value, byte: Value) -> Value:
    """The register after one more byte (``CRC_BITS`` wide, no final inversion; preset
    `protocol.CRC_INIT`), combinational: each bit an XOR of bits of ``crc ^ byte``."""
    x = crc[:CRC_BITS] ^ byte[:8]
    return Cat(*[reduce(lambda a, b: a ^ b, [x[j] for j in range(CRC_BITS) if mask >> j & 1])
                 for mask in _TAPS])
