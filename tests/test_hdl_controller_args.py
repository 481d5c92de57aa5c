"""The RTL controller refuses what it does not implement, naming it (no elaboration needed)."""

import gc
import warnings
from dataclasses import replace

import pytest
from amaranth.hdl import UnusedElaboratable

from hdl.controller import Controller
from model.fixed import derive
from model.params import DEFAULT


@pytest.fixture(autouse=True)
def _discard_controllers():
    """The controllers built here are never elaborated (on purpose): collect them now, quietly."""
    yield
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnusedElaboratable)
        gc.collect()


def test_accepts_the_default_protocol():
    assert Controller(fixed=derive(DEFAULT), lanes=4).lanes == 4


@pytest.mark.parametrize("section,field,value,name", [
    ("activity", "hysteresis", 2048, "act_hysteresis"),
    ("learning", "interrupt_on_winner_change", True, "winner_interrupt"),
    ("learning", "start_hold_ms", 300, "start_hold_ticks"),
    ("learning", "regime_from_start", True, "regime_from_start"),
    ("learning", "relearn_after_ms", 10000, "relearn_ticks"),
    ("learning", "turn_epoch_ms", 2000, "turn_epoch_ticks"),
])
def test_refuses_protocol_variants(section, field, value, name):
    params = replace(DEFAULT, **{section: replace(getattr(DEFAULT, section), **{field: value})})
    with pytest.raises(ValueError, match=name):
        Controller(fixed=derive(params))


@pytest.mark.parametrize("lanes", [0, 3, 32, True, "4"])
def test_refuses_bad_lanes(lanes):
    with pytest.raises(ValueError, match="lanes"):
        Controller(fixed=derive(DEFAULT), lanes=lanes)
