"""model.blocks.selforg.movement_orders: the order in which each layer-4 neuron learns its three
movements, fixed (forward, away, toward) by default, or Sec. V's random order drawn per neuron
from the seed, independently between neurons and between seeds."""

from collections import Counter
from dataclasses import replace

from model import topology as T
from model.blocks.selforg import PERMUTATIONS, movement_orders
from model.controller import GoldenController
from model.params import DEFAULT

FORWARD, LEFT, RIGHT = (T.L5_NAMES.index(m) for m in ("forward", "left", "right"))
RANDOM = replace(DEFAULT, learning=replace(DEFAULT.learning, away_first=False))


def test_away_first_is_forward_then_away_then_toward_for_each_cluster():
    orders = [PERMUTATIONS[k] for k in movement_orders(7, away_first=True)]
    assert len(orders) == T.N_L4
    # the left cluster follows the wall on the left: away is a right turn
    assert orders[:T.N_L3] == [(FORWARD, RIGHT, LEFT)] * T.N_L3
    assert orders[T.N_L3:] == [(FORWARD, LEFT, RIGHT)] * T.N_L3
    assert movement_orders(0, away_first=True) == movement_orders(7, away_first=True)
    assert DEFAULT.learning.away_first is True


def test_random_orders_are_uniform_over_the_six():
    draws = Counter(k for seed in range(200) for k in movement_orders(seed, away_first=False))
    assert set(draws) == set(range(6)) and len(PERMUTATIONS) == 6
    n = 200 * T.N_L4
    for k in range(6):          # 1/6 of 7200 is 1200, sd 32
        assert abs(draws[k] - n / 6) < 150, draws


def test_random_orders_are_independent_between_seeds_and_neurons():
    by_seed = {s: movement_orders(s, away_first=False) for s in range(100)}
    assert by_seed[3] == movement_orders(3, away_first=False)          # deterministic
    # no seed repeats another's list shifted by one neuron (as a shift register's states would)
    for a in by_seed.values():
        for b in by_seed.values():
            assert a[1:] != b[:-1]
    # the first-grown neurons of a cluster are as random as the others
    first = Counter(k for o in by_seed.values() for k in o[:6] + o[T.N_L3:T.N_L3 + 6])
    assert max(first.values()) < 0.25 * 1200, first


def test_the_controller_starts_with_the_orders_of_its_seed():
    for seed in (0, 1):
        g = GoldenController(params=RANDOM, seed=seed)
        assert list(g.state.order) == movement_orders(seed, away_first=False)
    assert list(GoldenController(params=RANDOM, seed=0).state.order) != \
        list(GoldenController(params=RANDOM, seed=1).state.order)
    assert list(GoldenController(seed=5).state.order) == movement_orders(5, away_first=True)
