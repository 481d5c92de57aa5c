# amaranth: UnusedElaboratable=no
"""`hdl.link.runner.TickRunner` in Amaranth's simulator: a frame's ticks in burst mode, a
repeated seq answered again without a tick and with the counters latched for the first
answer, a new seq run again; the constructor's checks."""

import pytest
from amaranth.sim import Simulator

from hdl.link.runner import TickRunner


def test_refuses_bad_widths():
    with pytest.raises(ValueError, match="dist_bits"):
        TickRunner(dist_bits=0)


def test_repeat_runs_no_tick():
    dut = TickRunner(dist_bits=11)
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    log = []

    async def controller(ctx):        # busy for 3 cycles after each tick it takes
        busy = 0
        async for _clk, _rst, tick in ctx.tick().sample(dut.tick):
            if busy:
                busy -= 1
            elif tick:
                log.append("tick")
                busy = 3
            ctx.set(dut.busy, int(busy > 0))

    async def tb(ctx):
        async def frame(seq, n_ticks, rejected):
            while not ctx.get(dut.accept):
                await ctx.tick()
            ctx.set(dut.rejected, rejected)
            ctx.set(dut.seq, seq)
            ctx.set(dut.n_ticks, n_ticks)
            ctx.set(dut.burst, 1)
            ctx.set(dut.d_left, 100 + seq)
            ctx.set(dut.frame_valid, 1)
            await ctx.tick()
            ctx.set(dut.frame_valid, 0)
            for _ in range(200):
                if ctx.get(dut.resp_start):
                    break
                await ctx.tick()
            log.append(("answer", ctx.get(dut.resp_seq), ctx.get(dut.resp_repeat),
                        ctx.get(dut.hold_d_left)))
            await ctx.tick()
            log.append(("counters", ctx.get(dut.resp_rejected)))
            ctx.set(dut.resp_busy, 1)
            await ctx.tick().repeat(3)
            ctx.set(dut.resp_busy, 0)
            await ctx.tick()
        await frame(3, 2, rejected=5)
        await frame(3, 2, rejected=6)         # the same seq: the stored answer
        await frame(4, 1, rejected=7)
    sim.add_process(controller)
    sim.add_testbench(tb)
    sim.run_until(1e-3)
    assert log == ["tick", "tick", ("answer", 3, 0, 103), ("counters", 5),
                   ("answer", 3, 1, 103), ("counters", 5),
                   "tick", ("answer", 4, 0, 104), ("counters", 7)]
