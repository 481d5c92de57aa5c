# amaranth: UnusedElaboratable=no
"""The sequencer controller (`hdl.seq.SequencerController`) against the golden model, cycle by
cycle: the port protocol.

One Verilator build (default parameters, controller seed 0). For every tick the motor output
must equal the golden model's and ``done`` must be high, ``busy`` low, exactly
`SequencerController.cycles_per_tick` cycles after the request; every CHECK_EVERY ticks, at
the start and at the end, the whole RAM is read from the simulator and compared with every
golden state array (`Layout.state`), at the start and the end also through the readback port
``rb_addr`` / ``rb_data``. The streams are short: a tick is 8 412 cycles (counted with a
Timer, `Run.cycles_later`, so that Python wakes once per tick). They are the first ticks of the
closed-loop frames of exp1 and of the random frames of `cocotb_tests.stimulus` (every
VETOED_EVERY-th frame vetoed on its first tick, as a host raises it: no learning movement runs
this early, so the state must be as if it were not, and the vetoed end itself is
tests/test_seq_program.py's); then requests during the init run and during a tick (ignored,
sticky ``overrun``) and a reset in the middle of a tick (the init run again, the initial
state). The long streams (20 000 ticks each, the learning stress configuration too) run
through the Verilator harness: tests/test_seq_rtl.py.

Environment: SNN_SEQ_LOOP_TICKS, SNN_SEQ_RANDOM_TICKS (default 60 each), SNN_SEQ_CHECK_EVERY
(10).
"""

from __future__ import annotations

import os
import random
import time

import cocotb
from cocotb.triggers import ClockCycles, FallingEdge, Timer

from cocotb_tests.stimulus import CONFIGS, SEED, closed_loop_frames, random_frames
from hdl.seq.controller import SequencerController
from hdl.verilated.cocotb_runner import CLOCK_PERIOD_NS, Tb, run_cocotb, stimulus_seed
from model.controller import GoldenController
from model.fixed import derive
from model.frame import SensorFrame

LOOP_TICKS = int(os.environ.get("SNN_SEQ_LOOP_TICKS", "60"))
RANDOM_TICKS = int(os.environ.get("SNN_SEQ_RANDOM_TICKS", "60"))
CHECK_EVERY = int(os.environ.get("SNN_SEQ_CHECK_EVERY", "10"))
CONFIG = "default"
VETOED_EVERY = 3


def make_controller(name: str) -> SequencerController:
    return SequencerController(fixed=derive(CONFIGS[name]), seed=SEED)


class Run:
    """One stream: the golden model in this process, the DUT tick by tick."""

    def __init__(self, dut):
        self.dut = dut
        self.tb = Tb(dut)
        self.ctl = make_controller(CONFIG)
        self.layout = self.ctl.layout
        self.cycles = self.ctl.cycles_per_tick
        self.golden = GoldenController(params=CONFIGS[CONFIG], seed=SEED)
        self.ram = [dut.core.dram[i]._handle for i in range(self.layout.ram_used)]
        self.errors: list[str] = []
        self.ticks = self.compares = self.readbacks = self.motor_changes = 0

    async def reset(self, first: bool):
        """Reset (starting the clock the first time), then wait for the end of the init run."""
        self.tb.set("tick", 0)
        if first:
            await self.tb.start()
        else:
            self.tb.set("rst", 1)
            await FallingEdge(self.dut.clk)
            await FallingEdge(self.dut.clk)
            self.tb.set("rst", 0)
        await FallingEdge(self.dut.clk)
        while self.tb.get("busy"):
            await FallingEdge(self.dut.clk)

    async def cycles_later(self, n: int):
        """From a falling clock edge to the n-th falling edge after it, Python woken once: a
        Timer to a quarter period before that edge (after its cycle's rising edge), then the
        edge. ClockCycles would wake Python on every edge."""
        await Timer(n * CLOCK_PERIOD_NS * 1000 - CLOCK_PERIOD_NS * 250, unit="ps")
        await FallingEdge(self.dut.clk)

    def _ram(self) -> list[int]:
        words = [int(h.get_signal_val_binstr(), 2) for h in self.ram]
        return [w - (1 << 48) if w >> 47 else w for w in words]

    async def _readback(self) -> list[int]:
        latency = self.ctl.rb_latency
        out = []
        for a in range(self.layout.ram_used):
            self.tb.set("rb_addr", a)
            await ClockCycles(self.dut.clk, latency)
            await FallingEdge(self.dut.clk)
            w = self.tb.get("rb_data")
            out.append(w - (1 << 48) if w >> 47 else w)
        return out

    async def compare(self, through_port: bool = False):
        words = self._ram()
        if through_port:
            port = await self._readback()
            if port != words:
                self.errors.append(f"tick {self.ticks}: readback port differs from the RAM")
            self.readbacks += 1
        bad = self.layout.diff(words, self.golden.state, self.golden.hold)
        if bad:
            self.errors.append(f"tick {self.ticks}: state differs: "
                               + "; ".join(str(d) for d in bad))
        self.compares += 1

    async def tick(self, mm, sonar: int, follow: int, want_motor: int, hold: int = 1,
                   vetoed: int = 0):
        """Request a tick mid-cycle (cycle 0), ``tick`` held high for ``hold`` cycles (the
        later ones while busy); ``done`` must be high, ``busy`` low, in cycle
        `cycles_per_tick`, and the motor command the golden model's."""
        tb, clk = self.tb, self.dut.clk
        for name, v in zip(("d_left", "d_front", "d_right"), mm):
            tb.set(name, v)
        tb.set("closest_sonar", sonar)
        tb.set("follow", follow)
        tb.set("vetoed", vetoed)
        tb.set("tick", 1)
        for _ in range(hold):
            await FallingEdge(clk)
        tb.set("tick", 0)
        await self.cycles_later(self.cycles - hold)
        if not tb.get("done") or tb.get("busy"):
            self.errors.append(f"tick {self.ticks}: done not {self.cycles} cycles after the "
                               f"request")
            while tb.get("busy"):
                await FallingEdge(clk)
        motor = tb.get("motor")
        if motor != want_motor:
            self.errors.append(f"tick {self.ticks}: motor {motor}, golden {want_motor}")
        self.ticks += 1

    async def stream(self, frames, n_ticks: int, label: str, vetoed_every: int = 0):
        """``frames`` (step, mm, sonar, follow), each held ``step`` ticks; with vetoed_every,
        every vetoed_every-th frame vetoed on its first tick."""
        t0 = time.perf_counter()
        await self.compare(through_port=True)
        last = 0
        for n, (step, mm, sonar, follow) in enumerate(frames, 1):
            step = min(step, n_ticks - self.ticks)
            vetoed = vetoed_every > 0 and n % vetoed_every == 0
            frame = SensorFrame(*(d / 1000.0 for d in mm), sonar, follow, vetoed=vetoed)
            moves = self.golden.run_trace(frame, step)
            for k in range(step):
                prev = int(self.tb.get("motor"))
                await self.tick(mm, sonar, follow, int(moves[k]), vetoed=int(vetoed and k == 0))
                self.motor_changes += int(moves[k]) != prev
            if self.ticks - last >= CHECK_EVERY or self.ticks == n_ticks:
                await self.compare(through_port=self.ticks == n_ticks)
                last = self.ticks
            if self.ticks == n_ticks or len(self.errors) > 20:
                break
        S = self.golden.state
        self.dut._log.info(
            f"{label}: {self.ticks} ticks, {self.cycles} cycles each, in "
            f"{time.perf_counter() - t0:.1f} s; state compared {self.compares} times "
            f"({self.readbacks} through the readback port); grown: L2 {list(S.cnt2)}, "
            f"L3 {list(S.cnt3)}, L5 connections {int(S.l5_conn.sum())}, complete "
            f"{int(S.complete.sum())}, cut {int(S.cut.sum())}, epochs {int(S.log_n[0])}; "
            f"motor changes {self.motor_changes}; errors {len(self.errors)}")
        assert not self.errors, "\n".join(self.errors[:20])
        assert self.ticks == n_ticks


@cocotb.test()
async def closed_loop(dut):
    run = Run(dut)
    await run.reset(first=True)
    await run.stream(closed_loop_frames(LOOP_TICKS), LOOP_TICKS, "closed loop (exp1)")


@cocotb.test()
async def random_frames_test(dut):
    run = Run(dut)
    await run.reset(first=True)
    await run.stream(random_frames(random.Random(stimulus_seed()), run.golden.fixed.d_max_mm),
                     RANDOM_TICKS, "random frames", vetoed_every=VETOED_EVERY)


@cocotb.test()
async def overrun_and_reset(dut):
    run = Run(dut)
    tb, clk = run.tb, dut.clk
    frames = list(closed_loop_frames(40))
    tb.set("tick", 0)
    await tb.start()
    # a request during the init run: ignored, overrun set, the init run goes on
    await FallingEdge(clk)
    assert tb.get("busy")
    tb.set("tick", 1)
    await FallingEdge(clk)
    tb.set("tick", 0)
    assert tb.get("overrun") == 1
    while tb.get("busy"):
        await FallingEdge(clk)
    await run.compare()
    # a reset clears it; the 5th tick's request held for 3 cycles (2 while busy): overrun set,
    # one tick run
    await run.reset(first=False)
    assert tb.get("overrun") == 0
    _, mm, sonar, follow = frames[0]
    frame = SensorFrame(*(d / 1000.0 for d in mm), sonar, follow)
    for k in range(5):
        want = int(run.golden.run_trace(frame, 1)[0])
        await run.tick(mm, sonar, follow, want, hold=3 if k == 4 else 1)
    assert tb.get("overrun") == 1
    await run.compare()
    # a reset in the middle of a tick: the init run again, the initial state, overrun cleared
    tb.set("tick", 1)
    await FallingEdge(clk)
    tb.set("tick", 0)
    await run.cycles_later(run.cycles // 2)
    assert tb.get("busy")
    await run.reset(first=False)
    assert tb.get("overrun") == 0
    run.golden = GoldenController(params=CONFIGS[CONFIG], seed=SEED)
    run.ticks = 0
    await run.stream(iter(frames), 40, "after a reset mid-tick")


def test_sequencer_controller():
    run_cocotb(make_controller("default"), name="seq_controller",
               test_module="cocotb_tests.test_seq_controller", min_tests=3,
               public={"core": ("dram",)})
