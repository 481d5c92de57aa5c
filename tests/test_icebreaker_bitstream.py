"""The iCEBreaker bitstream builds (`make bitstream BOARD=icebreaker`, about a minute): the
sequencer controller behind the UART link placed and routed on the iCE40UP5K, timing met at the
board's 12 MHz, and its report.json consistent with the controller it holds."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.xdist_group("test_icebreaker_bitstream")


def test_icebreaker_bitstream_builds_and_meets_timing():
    from fpga.build import BUILD_ROOT, build
    from hdl.seq.controller import cycles_per_tick
    from model.fixed import derive
    from model.params import DEFAULT
    r = build("icebreaker")
    assert r["error"] is None and r["placed"], r["nextpnr_errors"]
    assert r["device"] == "iCE40UP5K" and r["core"] == "sequencer" and r["clock_mhz"] == 12.0
    assert r["timing_met"] and r["fmax_mhz"] >= 12.0
    assert (BUILD_ROOT / "icebreaker" / r["bitstream"]).stat().st_size > 0
    for name, res in r["resources"].items():
        assert 0 < res["used"] <= res["total"], (name, res)
    assert r["resources"]["dsp"]["used"] <= 8 and r["synthesis_cells"]["SB_SPRAM256KA"] == 3
    cycles = cycles_per_tick(fixed=derive(DEFAULT), seed=0)
    assert r["cycles_per_tick_full_network"] == cycles
    # a tick ends before the next millisecond's request: the board keeps real time
    assert r["ticks_per_s"] == round(12e6 / cycles, 1) and r["real_time_factor"] >= 1.0
