# amaranth: UnusedElaboratable=no
"""`hdl.link.runner.TickRunner` in Amaranth's simulator: a frame's ticks in burst mode, a
repeated seq answered again without a tick and with the counters latched for the first
answer, a new seq run again; ``vetoed`` at the controller's input for the first tick of a frame
only (against the reference's rule, `hdl.link.reference.ReferenceBoard`), in burst and
real-time mode; the constructor's checks."""

import pytest
from amaranth.sim import Simulator

from hdl import contract
from hdl.link import protocol as P
from hdl.link.reference import ReferenceBoard
from hdl.link.runner import FIRST_TICK_FIELDS, FRAME_FIELDS, HELD_FIELDS, TickRunner


def test_refuses_bad_widths():
    with pytest.raises(ValueError, match="dist_bits"):
        TickRunner(dist_bits=0)


def test_frame_fields_are_the_controller_ports():
    assert FRAME_FIELDS == contract.FRAME_PORTS == HELD_FIELDS + FIRST_TICK_FIELDS
    assert FIRST_TICK_FIELDS == ("vetoed",)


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


# (seq, n_ticks, vetoed): multi-tick frames vetoed and not, a one-tick vetoed frame, a vetoed
# frame repeated (its repeat runs no tick, so raises vetoed nowhere), a repeat that is vetoed
# although its original was not
FRAMES = [(1, 4, 1), (2, 3, 0), (3, 1, 1), (4, 5, 1), (4, 5, 1), (5, 2, 0), (5, 2, 1), (6, 3, 1)]
BUSY_CYCLES = 5


def _run_vetoed(*, burst: bool):
    """FRAMES through the runner to a controller busy for BUSY_CYCLES after each tick it takes
    (a request while busy is ignored); per tick taken, ``hold_vetoed`` in its request cycle and
    every value it had while the controller was busy with it; and ``hold_vetoed`` in every
    cycle with no tick taken or running after a frame's first tick, until the next frame."""
    dut = TickRunner(dist_bits=11)
    sim = Simulator(dut)
    sim.add_clock(1e-6)
    ticks, idle_values = [], set()

    async def controller(ctx):
        busy, ticked = 0, False
        async for _clk, _rst, tick, vetoed, new in ctx.tick().sample(dut.tick, dut.hold_vetoed,
                                                                      dut.frame_valid):
            if busy:
                ticks[-1][1].add(vetoed)
                busy -= 1
            elif tick:
                ticks.append((vetoed, set()))
                busy, ticked = BUSY_CYCLES, True
            elif ticked:
                idle_values.add(vetoed)
            ticked = ticked and not new
            ctx.set(dut.busy, int(busy > 0))

    async def strobe(ctx):             # the millisecond timer, fast: every 3 busy times
        while True:
            ctx.set(dut.ms_strobe, 1)
            await ctx.tick()
            ctx.set(dut.ms_strobe, 0)
            await ctx.tick().repeat(3 * BUSY_CYCLES)

    async def tb(ctx):
        for seq, n_ticks, vetoed in FRAMES:
            while not ctx.get(dut.accept):
                await ctx.tick()
            ctx.set(dut.seq, seq)
            ctx.set(dut.n_ticks, n_ticks)
            ctx.set(dut.burst, int(burst))
            ctx.set(dut.vetoed, vetoed)
            ctx.set(dut.frame_valid, 1)
            await ctx.tick()
            ctx.set(dut.frame_valid, 0)
            ctx.set(dut.vetoed, 0)         # the parser's output may change: the runner holds it
            while not ctx.get(dut.resp_start):
                await ctx.tick()
            await ctx.tick()

    sim.add_process(controller)
    if not burst:
        sim.add_process(strobe)
    sim.add_testbench(tb)
    sim.run_until(2e-3)
    return ticks, idle_values


def _reference_vetoed():
    ref = ReferenceBoard(2000)
    for seq, n_ticks, vetoed in FRAMES:
        flags = P.FLAG_BURST | (P.FLAG_VETOED if vetoed else 0)
        for b in P.pack_request(seq, n_ticks, flags, 0, 0, 0):
            ref.feed(b)
    return ref.vetoed_ticks


@pytest.mark.parametrize("burst", [True, False], ids=["burst", "realtime"])
def test_vetoed_reaches_the_first_tick_of_a_frame_only(burst):
    ticks, idle_values = _run_vetoed(burst=burst)
    expected = _reference_vetoed()
    assert expected == [1, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0]
    assert [v for v, _ in ticks] == expected
    # steady while each tick runs (the controller may read it after the request cycle)
    assert [during for _, during in ticks] == [{v} for v in expected]
    assert idle_values == {0}
