"""The link's CRC: the host's (`protocol.crc32`, zlib) against the catalogue values of
CRC-32/ISO-HDLC, and the RTL's (`hdl.link.crc`, generated from `protocol.CRC_POLY`) against
zlib.crc32 in Amaranth's simulator."""

import random
import zlib

from amaranth import Module, Signal
from amaranth.sim import Simulator

from hdl.link import protocol as P
from hdl.link.crc import crc_next


def test_host_crc_is_the_catalogue_crc32():
    assert P.crc32(b"123456789") == 0xCBF43926        # CRC-32/ISO-HDLC check value
    assert P.crc32(b"") == 0
    assert P.CRC_RESIDUE == 0xDEBB20E3                 # its residue (register, not inverted)
    assert P.crc_bytes(b"123456789") == bytes([0x26, 0x39, 0xF4, 0xCB])
    assert P.check_crc(b"123456789" + bytes([0x26, 0x39, 0xF4, 0xCB]))
    assert not P.check_crc(b"123456788" + bytes([0x26, 0x39, 0xF4, 0xCB]))


def _rtl_crc(messages):
    """The register after each message, fed one byte per cycle from the preset, inverted."""
    m = Module()
    crc = Signal(P.CRC_BITS, init=P.CRC_INIT)
    byte, valid, clear = Signal(8), Signal(), Signal()
    with m.If(clear):
        m.d.sync += crc.eq(P.CRC_INIT)
    with m.Elif(valid):
        m.d.sync += crc.eq(crc_next(crc, byte))
    sim = Simulator(m)
    sim.add_clock(1e-6)
    out = []

    async def tb(ctx):
        for msg in messages:
            ctx.set(clear, 1)
            await ctx.tick()
            ctx.set(clear, 0)
            for b in msg:
                ctx.set(byte, b)
                ctx.set(valid, 1)
                await ctx.tick()
            ctx.set(valid, 0)
            out.append(ctx.get(crc) ^ P.CRC_INIT)
            out.append(ctx.get(crc))
    sim.add_testbench(tb)
    sim.run()
    return out[0::2], out[1::2]


def test_rtl_crc_equals_zlib():
    rng = random.Random(3)
    messages = [b"123456789", b"\x00", b"\xff" * 4, bytes(13)]
    messages += [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
                 for _ in range(60)]
    crcs, _ = _rtl_crc(messages)
    assert crcs == [zlib.crc32(msg) for msg in messages]
    # a message followed by its CRC leaves the residue the board checks
    framed = [msg + zlib.crc32(msg).to_bytes(4, "little") for msg in messages[:10]]
    _, registers = _rtl_crc(framed)
    assert registers == [0xDEBB20E3] * len(framed)


def _bitwise_step(reg: int, byte: int) -> int:
    """One byte into the reflected register, bit by bit from the definition."""
    for i in range(8):
        out = (reg ^ (byte >> i)) & 1
        reg = (reg >> 1) ^ (P.CRC_POLY if out else 0)
    return reg


def test_rtl_step_is_the_bitwise_definition_on_a_basis():
    # crc_next is an XOR network, linear over GF(2) in its 32 register and 8 data bits:
    # equal to the definition on all 40 unit vectors, it equals it on every input (the
    # proof, hdl.link.formal, relies on this)
    m = Module()
    reg, byte, out = Signal(P.CRC_BITS), Signal(8), Signal(P.CRC_BITS)
    m.d.comb += out.eq(crc_next(reg, byte))
    sim = Simulator(m)
    vectors = [(1 << i, 0) for i in range(P.CRC_BITS)] + [(0, 1 << j) for j in range(8)]
    got = []

    async def tb(ctx):
        for r, b in vectors:
            ctx.set(reg, r)
            ctx.set(byte, b)
            got.append(ctx.get(out))
    sim.add_testbench(tb)
    sim.run()
    assert got == [_bitwise_step(r, b) for r, b in vectors]
