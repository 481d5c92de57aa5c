"""The ULX3S board top (the P-lane controller behind the UART link) synthesises with the board
build's own Yosys script (`fpga.build.synthesize`, about two minutes; place and route is
`make bitstream BOARD=ulx3s`, about twelve): Yosys' ABC9 reintegration must not stop on its
assertion (`fpga.fit.ECP5_ABC9_PREPARE`), and the netlist fits the LFE5U-85F."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.xdist_group("test_ulx3s_synthesis")


def test_ulx3s_top_synthesises_and_fits(tmp_path):
    from fpga.build import synthesize
    cells = synthesize("ulx3s", tmp_path)
    luts = sum(n for name, n in cells.items() if name.startswith("LUT4"))
    assert 0 < luts <= 83_640
    assert 0 < cells.get("MULT18X18D", 0) <= 156
    assert 0 < cells.get("DP16KD", 0) <= 208
    assert (tmp_path / "top.json").stat().st_size > 0
