# amaranth: UnusedElaboratable=no
"""The Verilated `FrameParser` against the reference parser (`hdl.link.reference`) on seeded
corrupted requests (`sim.verification.fuzz_link`): identical verdicts case by case, none accepted.
Here FUZZ_REQUESTS cases (a few seconds); `make fuzz-link` runs 100 000.

The simulation side feeds the receiver's events straight into the parser (a byte every
BYTE_CYCLES cycles, a framing-error strobe, or an idle gap past the timeout), records every
``frame_valid`` strobe with the fields, and the counters after each case."""

from __future__ import annotations

import json
import os
from pathlib import Path

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import FallingEdge, RisingEdge, Timer

from hdl.link.reference import ERROR, GAP

FUZZ_REQUESTS = 4000
BYTE_CYCLES = 3             # cycles from one byte to the next (the receiver's are >= 40)
PERIOD_NS = 10
FIELDS = ("seq", "n_ticks", "d_left", "d_front", "d_right", "closest_sonar", "follow", "burst",
          "vetoed")


@cocotb.test()
async def parser_fuzz(dut):
    stim = json.loads(Path(os.environ["SNN_FUZZ_CASES"]).read_text())
    gap_ns = stim["gap_cycles"] * PERIOD_NS
    Clock(dut.clk, PERIOD_NS, unit="ns").start()
    dut.accept.value = 1
    dut.byte_valid.value = 0
    dut.byte_error.value = 0
    dut.rst.value = 1
    await Timer(3 * PERIOD_NS, unit="ns")
    await FallingEdge(dut.clk)
    dut.rst.value = 0
    current = [0]
    frames: list[list] = []

    async def monitor():
        while True:
            await RisingEdge(dut.frame_valid)
            await FallingEdge(dut.clk)
            frames.append([current[0]] + [int(getattr(dut, f).value) for f in FIELDS])
    cocotb.start_soon(monitor())

    verdicts = []
    rej0, drop0 = 0, 0
    for k, events in enumerate(stim["cases"]):
        current[0] = k
        n_before = len(frames)
        for e in events:
            if e == GAP:
                await Timer(gap_ns, unit="ns")
                continue
            if e == ERROR:
                dut.byte_error.value = 1
            else:
                dut.byte.value = e
                dut.byte_valid.value = 1
            await Timer(PERIOD_NS, unit="ns")
            dut.byte_valid.value = 0
            dut.byte_error.value = 0
            await Timer((BYTE_CYCLES - 1) * PERIOD_NS, unit="ns")
        rej, drop = int(dut.rejected.value), int(dut.dropped.value)
        verdicts.append({"frames": [f[1:] for f in frames[n_before:]],
                         "rejected": (rej - rej0) % 65536, "dropped": (drop - drop0) % 65536})
        rej0, drop0 = rej, drop
    Path(os.environ["SNN_FUZZ_VERDICTS"]).write_text(json.dumps(verdicts))


def test_parser_fuzz_against_the_reference():
    from sim.verification import fuzz_link
    result = fuzz_link.fuzz_requests(FUZZ_REQUESTS, seed=1)
    assert result["rtl_cases"] == FUZZ_REQUESTS
    assert result["differ"] == 0, result["first_differ"]
    assert result["accepted"] == 0 and result["rtl_accepted"] == 0, result["accepted_by_kind"]
