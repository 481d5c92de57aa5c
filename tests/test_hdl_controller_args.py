# amaranth: UnusedElaboratable=no
"""The RTL controller refuses what it does not implement, naming it (no elaboration needed), and
elaborates the protocol variants it does implement."""

import functools
from dataclasses import replace

import pytest
from amaranth.back import rtlil

from hdl.controller import Controller, has_hold
from model.fixed import derive
from model.params import DEFAULT, paper_protocol


PAPER = paper_protocol()          # every variant off


def _with(section, field, value):
    return replace(PAPER, **{section: replace(getattr(PAPER, section), **{field: value})})


def test_accepts_the_default_and_the_paper_protocol():
    assert Controller(fixed=derive(DEFAULT), lanes=4).lanes == 4
    assert has_hold(derive(DEFAULT))
    assert Controller(fixed=derive(PAPER), lanes=4).lanes == 4
    assert not has_hold(derive(PAPER))


@pytest.mark.parametrize("params, message", [
    (_with("learning", "turn_epoch_ms", 1500), "turn_epoch_ticks = 1500"),
    (_with("motor", "persist_until_layer1_change", True), "persist_l1 = 1"),
])
def test_refuses_what_it_does_not_implement(params, message):
    with pytest.raises(ValueError, match=message):
        Controller(fixed=derive(params))


@functools.cache
def _default_rtlil(lanes):
    return rtlil.convert(Controller(fixed=derive(PAPER), lanes=lanes))


# each variant alone on the paper's protocol (the logic and registers of its own `if`), at
# P = 2: two of the three ASE items of a relearned neuron share a bank (the cocotb builds of all
# of them are at P = 1 and 4)
@pytest.mark.parametrize("section,field,value,signal,hold", [
    ("activity", "hysteresis", 2048, "incumbent", False),
    ("learning", "interrupt_on_winner_change", True, None, False),
    ("learning", "start_hold_ms", 300, "hold_ticks", True),
    ("learning", "regime_from_start", True, "turn_regime_used", True),
    ("learning", "regime_from_layer1", True, "turn_regime_layer1", False),
    ("learning", "relearn_after_ms", 10000, "relearn_item", True),
])
def test_elaborates_each_variant(section, field, value, signal, hold, lanes=2):
    fx = derive(_with(section, field, value))
    assert has_hold(fx) == hold
    text = rtlil.convert(Controller(fixed=fx, lanes=lanes))
    default = _default_rtlil(lanes)
    assert text != default
    if signal is not None:
        assert f"\\{signal}" in text and f"\\{signal}" not in default
    assert ("hold_winner" in text) == hold


@pytest.mark.parametrize("lanes", [0, 3, 32, True, "4"])
def test_refuses_bad_lanes(lanes):
    with pytest.raises(ValueError, match="lanes"):
        Controller(fixed=derive(DEFAULT), lanes=lanes)
