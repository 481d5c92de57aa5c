# amaranth: UnusedElaboratable=no
"""`hdl.seq.SequencerController`: bad arguments are refused, naming them; the readback map
takes the lane controller's indices (`hdl.controller.Region`)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from hdl.controller import RB_LATENCY
from hdl.link import BoardLink
from hdl.seq import SequencerController
from model.fixed import derive
from model.params import DEFAULT, MotorParams


def _with(section, **changes):
    return replace(DEFAULT, **{section: replace(getattr(DEFAULT, section), **changes)})


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(fixed=DEFAULT), TypeError, "FixedParams"),
    (dict(fixed=derive(DEFAULT), seed=-1), ValueError, "seed"),
    (dict(fixed=derive(DEFAULT), ram="bram"), ValueError, "'bram'"),
    # protocol variants of the golden model that the sequencer does not implement
    (dict(fixed=derive(_with("learning", turn_epoch_ms=1500))), ValueError, "turn_epoch_ticks"),
    (dict(fixed=derive(replace(DEFAULT, motor=MotorParams(persist_until_layer1_change=True)))),
     ValueError, "persist_until_layer1_change"),
])
def test_bad_arguments(kwargs, error, message):
    with pytest.raises(error, match=message):
        SequencerController(**kwargs)


def test_readback_map_and_latency():
    ctl = SequencerController(fixed=derive(DEFAULT))
    L = ctl.layout
    assert ctl.rb_latency == RB_LATENCY
    assert ctl.rb_address("epoch", 5 << 2 | 2) == L.address("epoch", 5, 2)
    assert ctl.rb_address("n_in", 40 << 1 | 1) == L.address("n_in", 40, 1)
    assert ctl.rb_address("map3", 18 + 4) == L.address("map3", 1, 4)
    assert ctl.rb_address("clock", 0) == L.address("clock", 0)
    with pytest.raises(ValueError, match="'log'"):
        ctl.rb_address("log", 0)
    with pytest.raises(ValueError, match="outside"):
        ctl.rb_address("active", 11)


def test_board_link_refuses_a_name_for_a_design():
    with pytest.raises(TypeError, match="'sequencer'"):
        BoardLink(design="sequencer", clk_hz=12_000_000)
