"""The state schema (`model.state`) as the RTLs and the comparators use it: `diff` finds a change
of any one element of any array and says where, the sequencer's RAM layout and the lane
controller's readback map built from the schema are the memory maps the RTLs were built with,
the named episode fields, the widths, and the comparators built on `diff` keeping what they
compare."""

import itertools
import random
from types import SimpleNamespace

import numpy as np
import pytest

from cocotb_tests.stimulus import CONFIGS, SEED, random_frames
from hdl.seq.layout import RAM_ARRAYS, Layout
from hdl.verilated.probe import compare, same
from model import topology as T
from model.controller import GoldenController, initial_state
from model.fixed import ONE, derive
from model.frame import D_MAX_M, SensorFrame
from model.params import DEFAULT, ReceptorParams
from model.state import (DYNAMIC, EP_FIELDS, FIELD, FIELDS, HOLD, LOG_COLUMNS, STATIC, diff,
                         filled_log, initial, new_hold, readback_regions, width)
from sim.verification.cosim import state_differences


def _grown(config: str = "learning_stress", ticks: int = 6000) -> GoldenController:
    """A golden model after a random stream long enough to grow and learn."""
    g = GoldenController(params=CONFIGS[config], seed=SEED)
    done = 0
    for step, mm, sonar, follow in random_frames(random.Random(1), g.fixed.d_max_mm):
        step = min(step, ticks - done)
        g.run(SensorFrame(*(d / 1000.0 for d in mm), sonar, follow), step)
        done += step
        if done == ticks:
            return g


@pytest.fixture(scope="module")
def grown():
    return _grown()


def _copy(g: GoldenController) -> dict:
    out = {k: np.array(v) for k, v in g.state._asdict().items()}
    out["hold"] = np.array(g.hold)
    return out


def test_diff_finds_a_one_element_change_in_every_field(grown):
    a = _copy(grown)
    assert diff(a, _copy(grown)) == []
    rng = np.random.default_rng(0)
    for f in FIELDS + (HOLD,):
        b = _copy(grown)
        index = tuple(int(rng.integers(n)) for n in f.shape)
        b[f.name][index] += 1
        found = diff(a, b)
        assert [d.name for d in found] == [f.name], f.name
        d = found[0]
        assert d.at == (index,) and d.a == (a[f.name][index].item(),), (f.name, d)
        assert d.b == (a[f.name][index].item() + 1,) and f.name in str(d)
        assert diff(a, b, [k for k in a if k != f.name]) == []      # only where asked


def test_diff_names_the_first_differences_and_shapes():
    a = {"x": np.zeros((4, 3), np.int64), "y": np.zeros(2)}
    b = {k: v.copy() for k, v in a.items()}
    b["x"][1, 2] = 5
    b["x"][3, 0] = -1
    b["x"][3, 1] = 7
    (d,) = diff(a, b)
    assert (d.name, d.at, d.a, d.b) == ("x", ((1, 2), (3, 0), (3, 1)), (0, 0, 0), (5, -1, 7))
    assert diff(a, b, first=2)[0].at == ((1, 2), (3, 0))
    assert str(d) == "x differs at (1, 2), (3, 0), (3, 1): [0, 0, 0] against [5, -1, 7]"
    c = {"x": a["x"][:3], "y": a["y"]}
    assert diff(c, a) == [("x", (), (), (), ((3, 3), (4, 3)))]
    assert diff({"y": a["y"]}, a) == [("x", (), (), (), (None, (4, 3)))]
    assert str(diff({"y": a["y"]}, a)[0]) == "x: shapes None and (4, 3)"


def test_initial_is_the_golden_state_after_reset():
    g = GoldenController(seed=5)
    assert diff(initial(np.int64, ONE, 5, away_first=True), g.state) == []
    assert initial_state is initial
    assert list(new_hold()) == [-1, -1, 0, 0, 0, 0, 0]
    assert list(g.hold) == list(new_hold(g.fixed))
    persist = derive(CONFIGS["variants"])
    assert list(new_hold(persist)) == ([-1, -1, 0, 0, 0, 0, 0, 0, -1, -1, -1, -1]
                                       if persist.persist_l1 else [-1, -1, 0, 0, 0, 0, 0])


def test_episode_fields_by_name():
    assert EP_FIELDS == ("running", "l4", "movement", "tick", "changed", "l1_front", "l1_left",
                         "l1_right", "l1_orient")
    assert FIELD["ep"].shape == (len(EP_FIELDS),)


# the sequencer's RAM arrays and the lane controller's readback regions as the RTLs were built
# with them (hand-written)
SEQ_RAM = {
    "frame": (5,), "rec_phase": (5,), "rsp": (5,),
    "tx": (T.N_TERMINALS,), "ty": (T.N_TERMINALS,), "tu": (T.N_TERMINALS,),
    "t_live": (T.N_TERMINALS,),
    "nv": (T.N_NEURONS,), "nref": (T.N_NEURONS,), "n_live": (T.N_NEURONS,),
    "n_in": (T.N_NEURONS, 2), "spk_out": (T.N_NEURONS,), "act": (T.N_NEURONS,),
    "spk": (T.N_NEURONS,),
    "active": (T.N_CLUSTERS,), "map2": (2, T.N_L2), "cnt2": (2,), "map3": (2, T.N_L3),
    "cnt3": (2,),
    "l5_conn": (T.N_L4,), "complete": (T.N_L4,),
    "ase": (T.N_L4, 3), "epoch": (T.N_L4, 3), "cut": (T.N_L4, 3),
    "r_prev": (T.N_L4, 3), "v_prev": (T.N_L4, 3),
    "ep": (9,), "motor": (3,), "clock": (1,), "hold": (7,),
}
LANE_REGIONS = [
    ("rec_phase", 5, False, 1, 1),
    ("tx", T.N_TERMINALS, False, 1, 1), ("ty", T.N_TERMINALS, False, 1, 1),
    ("tu", T.N_TERMINALS, False, 1, 1), ("t_live", T.N_TERMINALS, False, 1, 1),
    ("t_src", T.N_TERMINALS, True, 1, 1), ("t_cls", T.N_TERMINALS, False, 1, 1),
    ("nv", T.N_NEURONS, False, 1, 1), ("nref", T.N_NEURONS, False, 1, 1),
    ("n_live", T.N_NEURONS, False, 1, 1), ("n_in", 2 * T.N_NEURONS, True, 2, 2),
    ("n_cls", T.N_NEURONS, False, 1, 1), ("spk_out", T.N_NEURONS, False, 1, 1),
    ("act", T.N_NEURONS, False, 1, 1), ("active", T.N_CLUSTERS, True, 1, 1),
    ("map2", 2 * T.N_L2, True, 1, 1), ("cnt2", 2, False, 1, 1),
    ("map3", 2 * T.N_L3, True, 1, 1), ("cnt3", 2, False, 1, 1),
    ("l5_conn", T.N_L4, False, 1, 1), ("complete", T.N_L4, False, 1, 1),
    ("order", T.N_L4, False, 1, 1),
    ("ase", 4 * T.N_L4, False, 4, 3), ("epoch", 4 * T.N_L4, False, 4, 3),
    ("cut", 4 * T.N_L4, False, 4, 3), ("r_prev", 4 * T.N_L4, False, 4, 3),
    ("v_prev", 4 * T.N_L4, True, 4, 3),
    ("ep", 9, True, 1, 1), ("motor", 3, False, 1, 1), ("clock", 1, False, 1, 1),
    ("hold", 7, True, 1, 1),
]


def test_the_sequencer_layout_is_the_schema_s():
    assert list(RAM_ARRAYS.items()) == list(SEQ_RAM.items())
    L = Layout(fixed=derive(DEFAULT), seed=SEED)
    at = 0
    for name, shape in SEQ_RAM.items():           # regions in order, a zero word before each
        at += 1
        assert L.ram[name].base == at, name
        at += int(np.prod(shape))
    assert L.ram_used == at
    # items first index fastest, the growth maps row by row
    for name, (a, b) in (("ase", (T.N_L4, 3)), ("n_in", (T.N_NEURONS, 2))):
        for i, k in itertools.product(range(a), range(b)):
            assert L.address(name, i, k) == L.ram[name].base + k * a + i
    for side, pair in itertools.product(range(2), range(T.N_L2)):
        assert L.address("map2", side, pair) == L.ram["map2"].base + side * T.N_L2 + pair
    # Layout.state puts every word back where the golden array has it
    ram = np.arange(L.ram_used, dtype=np.int64)
    state = L.state(ram)
    assert set(state) == set(SEQ_RAM) - {"frame", "rsp", "spk"}
    assert state["ase"][5, 2] == L.address("ase", 5, 2)
    assert state["map3"][1, 4] == L.address("map3", 1, 4)


def test_the_sequencer_diff_finds_what_differs():
    g = GoldenController(seed=SEED)
    L = Layout(fixed=g.fixed, seed=SEED)
    ram = np.zeros(L.ram_used, np.int64)
    for name, a in {**g.state._asdict(), "hold": g.hold}.items():
        if name in L.ram:
            r = L.ram[name]
            items = FIELD[name].items
            ram[r.base:r.base + r.depth] = np.asarray(a).reshape(-1, order="F" if items else "C")
    assert L.diff(ram, g.state, g.hold) == []
    ram[L.address("ase", 3, 1)] += 1
    ram[L.address("hold", 2)] = 9
    found = L.diff(ram, g.state, g.hold)
    assert [(d.name, d.at) for d in found] == [("ase", ((3, 1),)), ("hold", ((2,),))]


def test_the_lane_readback_map_is_the_schema_s():
    assert [tuple(r) for r in readback_regions()] == LANE_REGIONS
    from hdl.controller import REGIONS
    assert [(r.name, r.depth, r.signed, r.stride, r.columns) for r in REGIONS] == LANE_REGIONS
    assert [r.number for r in REGIONS] == list(range(len(LANE_REGIONS)))


def test_roles():
    assert STATIC == ("t_src", "t_cls", "n_cls", "order")
    assert set(DYNAMIC) == {f.name for f in FIELDS} - set(STATIC) - {"log", "log_n"}


def test_every_value_fits_its_width():
    for config in ("learning_stress", "variants"):
        g = _grown(config, 4000)
        values = {**g.state._asdict(), "hold": g.hold}
        for f in FIELDS + (HOLD,):
            w = width(f.name, g.fixed)
            if w is None:
                assert f.name in ("clock", "log", "log_n", "r_prev", "v_prev"), f.name
                continue
            v = np.asarray(values[f.name])
            lo, hi = (-(1 << (w - 1)), 1 << (w - 1)) if f.signed else (0, 1 << w)
            assert lo <= v.min() and v.max() < hi, (config, f.name, w, v.min(), v.max())
    fx = derive(DEFAULT)
    assert width("nv", fx) == 37 and width("ase", fx) == 24 and width("cut", fx) == 1
    assert width("n_in", fx) == 8 and width("active", fx) == 8 and width("order", fx) == 3
    with pytest.raises(TypeError, match="FixedParams"):
        width("nv", DEFAULT)
    with pytest.raises(ValueError, match="no state array"):
        width("nope", fx)


def test_d_max_once():
    assert derive(DEFAULT).d_max_mm == 2000 == round(D_MAX_M * 1000)
    assert not hasattr(ReceptorParams(), "d_max_m")


def test_filled_log(grown):
    S = grown.state
    n = int(S.log_n[0])
    assert n > 0
    log = filled_log(S, ("tick", "ase"))
    assert log.shape == (n, 2)
    assert np.array_equal(log, S.log[:n][:, [0, 4]])
    assert LOG_COLUMNS.index("delta") == 6 and filled_log(S).shape == (n, 7)


def test_the_lane_comparators_find_a_one_element_change(grown):
    from hdl.verilated.probe import FIELDS as PROBE_FIELDS
    gold = {k: np.asarray(v).reshape(-1).astype(np.int64) for k, v in _copy(grown).items()
            if k not in ("log",)}
    names = PROBE_FIELDS + ("hold",)
    rtl = {k: v.copy() for k, v in gold.items()}
    errors: list[str] = []
    log = SimpleNamespace(error=errors.append)
    assert same(rtl, gold, names) and compare(rtl, gold, names, 7, log, []) == 0
    rtl["epoch"][40] += 1
    rtl["hold"][0] = 3
    kept: list[str] = []
    assert not same(rtl, gold, names)
    assert compare(rtl, gold, names, 7, log, kept) == 2
    assert kept == errors and "tick 7: epoch differs at 40" in kept[0] and "hold" in kept[1]
    rtl["ep"] = rtl["ep"][:-1]
    assert not same(rtl, gold, names)


def test_the_cosim_comparison_keeps_its_columns_and_rows(grown):
    def ctl(g):
        S = type(g.state)(*(np.array(v) for v in g.state))
        return SimpleNamespace(state=S, hold=np.array(g.hold))
    a, b = ctl(grown), ctl(grown)
    n = int(b.state.log_n[0])
    assert state_differences(a, b, hold=True) == []
    a.state.log[n - 1, 5] += 1          # r and delta are not in the RTL's log
    a.state.log[n - 1, 6] += 1
    a.state.log[n + 1, 0] += 1          # nor is a row past log_n
    a.hold[3] += 1                      # nor the variants' state without hold
    assert state_differences(a, b, hold=False) == []
    assert [d.name for d in state_differences(a, b, hold=True)] == ["hold"]
    a.state.log[n - 1, 4] += 1
    a.state.tx[3] += 1
    found = state_differences(a, b, hold=False)
    assert [(d.name, d.at) for d in found] == [("tx", ((3,),)), ("log", ((n - 1, 4),))]
    a.state.log_n[0] -= 1
    assert {d.name for d in state_differences(a, b, hold=False)} == {"tx", "log", "log_n"}
