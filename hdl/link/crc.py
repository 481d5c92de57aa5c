"""CRC-8 of `protocol` (polynomial 0x07, MSB first) as combinational logic."""

from __future__ import annotations

from functools import reduce

from amaranth import Cat, Value

from .protocol import CRC_POLY

__all__ = ["crc8_next"]


def _taps() -> list[int]:
    """For each bit of the next CRC, the mask of the bits of ``crc ^ byte`` XORed into it.

    The eight shift-and-conditional-XOR steps are linear over GF(2), so they are run here on
    masks (bit j of a mask: input bit j contributes). Built as the nested `Mux` of the steps,
    each step would use the previous one three times: 3**8 copies of the tree in the netlist
    (the board model ran 20x slower in Verilator)."""
    c = [1 << i for i in range(8)]
    for _ in range(8):
        shifted = [0] + c[:7]
        c = [shifted[i] ^ (c[7] if CRC_POLY >> i & 1 else 0) for i in range(8)]
    return c


_TAPS = _taps()


def crc8_next(crc: Value, byte: Value) -> Value:
    """The CRC register after one more byte (`protocol.crc8` of one byte from ``crc``),
    combinational: each bit an XOR of bits of ``crc ^ byte``."""
    x = (crc ^ byte)[:8]
    return Cat(*[reduce(lambda a, b: a ^ b, [x[j] for j in range(8) if mask >> j & 1])
                 for mask in _TAPS])
