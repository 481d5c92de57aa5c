"""The link's proof (`hdl.link.formal`, SymbiYosys + z3): it passes for the parser and runner
as they are, and fails for a parser that checks the wrong CRC residue, for a parser that is
not gated by the runner and for a runner that holds vetoed into the cycle the frame's first
tick ends, when a burst frame's second tick is requested (so the properties are not
vacuous)."""

import pytest

from hdl.link import protocol as P
from hdl.link.formal import LinkProperties, run
from hdl.link.parser import FrameParser
from hdl.link.runner import TickRunner

pytestmark = pytest.mark.xdist_group("link_formal")


class WrongResidue(FrameParser):
    _CRC_RESIDUE = P.CRC_RESIDUE ^ 1


class VetoedTooLong(TickRunner):
    def _first_tick(self, first, first_busy):
        return first | first_busy


def test_proof_passes(tmp_path):
    passed, seconds, log = run(tmp_path)
    assert passed, log[-3000:]
    assert "successful proof by k-induction" in log


@pytest.mark.parametrize("top, message", [
    (lambda: LinkProperties(parser=WrongResidue), "without a good CRC"),
    (lambda: LinkProperties(gate=False), "while a tick runs"),
    (lambda: LinkProperties(runner=VetoedTooLong), "vetoed"),
])
def test_mutants_fail(tmp_path, top, message):
    passed, _seconds, log = run(tmp_path, top())
    assert not passed and "FAIL" in log
    assert message in log or "Assert failed" in log, log[-3000:]
