"""The link's receiver, transmitter and request parser in Amaranth's simulator (small and fast;
the whole board top runs under Verilator in test_board.py): a transmitter looped back into the
receiver at 8 cycles per bit, requests and injections whose fate docs/protocol.md defines."""

from amaranth import Module
from amaranth.sim import Simulator

from hdl.link import protocol as P
from hdl.link.parser import FrameParser
from hdl.link.uart import UARTRx, UARTTx

DIV = 8
TIMEOUT = 400


def _run(script):
    """script(send, idle) -> None, in the testbench; returns (frames, rejected, dropped)."""
    m = Module()
    m.submodules.rx = rx = UARTRx(divisor=DIV)
    m.submodules.tx = tx = UARTTx(divisor=DIV)
    m.submodules.p = p = FrameParser(d_max_mm=2000, timeout=TIMEOUT)
    m.d.comb += [p.byte.eq(rx.data), p.byte_valid.eq(rx.valid), p.byte_error.eq(rx.error),
                 p.accept.eq(1), rx.rx.eq(tx.tx)]
    sim = Simulator(m)
    sim.add_clock(1e-6)
    frames, counts = [], {}
    fields = (p.seq, p.n_ticks, p.d_left, p.d_front, p.d_right, p.closest_sonar, p.follow,
              p.burst, p.vetoed)

    async def tb(ctx):
        async def send(data):
            for b in data:
                while not ctx.get(tx.ready):
                    await ctx.tick()
                ctx.set(tx.data, b)
                ctx.set(tx.valid, 1)
                await ctx.tick()
                ctx.set(tx.valid, 0)

        async def idle(cycles):
            await ctx.tick().repeat(cycles)
        await script(send, idle)
        await idle(20 * DIV + TIMEOUT)
        counts.update(rejected=ctx.get(p.rejected), dropped=ctx.get(p.dropped))

    async def mon(ctx):
        async for _clk, _rst, valid, *values in ctx.tick().sample(p.frame_valid, *fields):
            if valid:
                frames.append(tuple(values))

    sim.add_testbench(tb)
    sim.add_process(mon)
    sim.run_until(0.05)
    return frames, counts["rejected"], counts["dropped"]


def test_parser_accepts_only_checked_frames():
    good = P.pack_request(7, 10, 0x13, 1234, 2000, 5)

    async def script(send, idle):
        await send(good)                                        # accepted
        await send(good[:5])                                    # truncated: timeout
        await idle(TIMEOUT + 50)
        for pos in range(1, P.REQUEST_LENGTH):                  # one flipped bit anywhere
            bad = bytearray(good)
            bad[pos] ^= 1 << (pos % 8)
            await send(bytes(bad))
        await send(b"\x00\x11\x5a")                             # garbage: dropped
        await send(P.pack_request(8, 0, 0x13, 1, 2, 3))         # n_ticks 0
        await send(P.pack_request(8, 1, 0x93, 1, 2, 3))         # reserved flag bit 7
        await send(P.pack_request(8, 1, 0xD3, 1, 2, 3))         # bit 7 with bit 6
        await send(P.pack_request(8, 1, 0x13, 1, 2001, 3))      # d_front > 2000
        await send(P.pack_request(9, 255, 0x2F, 0, 0, 2000))    # accepted: burst, sonar 15
        await send(P.pack_request(10, 3, 0x42, 7, 8, 9))        # accepted: vetoed, sonar 2

    frames, rejected, dropped = _run(script)
    assert frames == [(7, 10, 1234, 2000, 5, 3, 1, 0, 0), (9, 255, 0, 0, 2000, 15, 0, 1, 0),
                      (10, 3, 7, 8, 9, 2, 0, 0, 1)]
    assert rejected == 1 + (P.REQUEST_LENGTH - 1) + 4
    assert dropped == 3


def test_parser_resynchronises_after_a_truncated_frame():
    good = P.pack_request(1, 5, 0x00, 10, 20, 30)

    async def script(send, idle):
        await send(good[:7])
        await send(good)          # without the idle gap: eaten by the truncated frame
        await idle(TIMEOUT + 50)
        await send(good)          # after the timeout: accepted

    frames, rejected, dropped = _run(script)
    # the bytes completing the first frame fail its CRC; the rest of the second are garbage
    # outside a frame, unless one of them is a sync byte
    tail = good[P.REQUEST_LENGTH - 7:]
    assert frames == [(1, 5, 10, 20, 30, 0, 0, 0, 0)]
    assert P.SYNC_REQUEST not in tail and rejected == 1 and dropped == len(tail)
