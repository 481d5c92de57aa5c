"""`fpga.fit.multiplier_bound`: the cycles a fully grown tick needs on a part's multiplier
blocks."""

import pytest

from fpga.fit import multiplier_bound

# The fully grown network (docs/hardware.md): 100 neurons, 110 terminals, 36 layer-4 neurons,
# each connected to the three layer-5 neurons.
NEURONS, TERMINALS, L4, L5_ITEMS = 100, 110, 36, 3 * 36


def blocks(syn=0, mem=0, gate=0, l5=0):
    return {"SynapseUnit": syn, "MembraneUnit": mem, "GateInput": gate, "Layer5Input": l5}


@pytest.mark.parametrize("unit, items", [
    (dict(syn=1), TERMINALS), (dict(mem=1), NEURONS), (dict(gate=1), L4), (dict(l5=1), L5_ITEMS)])
def test_each_unit_is_used_once_per_item_of_its_pass(unit, items):
    assert multiplier_bound(blocks(**unit), 1) == (items, items)


def test_uses_add_up_and_cycles_round_up():
    uses = 20 * TERMINALS + 5 * NEURONS + 3 * L4 + 4 * L5_ITEMS       # 3 240
    assert multiplier_bound(blocks(20, 5, 3, 4), 8) == (uses, (uses + 7) // 8)
    assert multiplier_bound(blocks(20, 5, 3, 4), 8)[1] == 405


@pytest.mark.parametrize("capacity", [0, -8, 2.5, None])
def test_an_impossible_capacity_is_refused(capacity):
    with pytest.raises(ValueError, match="capacity"):
        multiplier_bound(blocks(1, 1, 1, 1), capacity)
