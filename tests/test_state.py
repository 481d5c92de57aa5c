"""The state schema (`model.state`): the views lie in the flat buffers the kernel is handed, and
the kernel's entry rebuilds exactly those views."""

import numpy as np

from model import topology as T
from model.controller import make_controller
from model.frame import SensorFrame
from model.state import FIELDS, INT, LOG, NUM, allocate, views


def test_every_field_is_a_view_of_its_buffer_and_none_overlap():
    S, buffers = allocate(np.int64, 1 << 26, seed=3, away_first=False)
    owner = {NUM: buffers.nums, INT: buffers.ints, LOG: buffers.log}
    for f in FIELDS:
        a = getattr(S, f.name)
        assert a.shape == f.shape and np.shares_memory(a, owner[f.kind]), f.name
    for kind, buf in owner.items():
        # every element of the buffer belongs to exactly one field
        covered = np.zeros(buf.size, np.int64)
        for f in FIELDS:
            if f.kind == kind:
                lo = (getattr(S, f.name).__array_interface__["data"][0]
                      - buf.__array_interface__["data"][0]) // buf.itemsize
                covered[lo:lo + int(np.prod(f.shape))] += 1
        assert (covered == 1).all(), kind
    again = views(buffers)
    assert all(np.shares_memory(getattr(again, f.name), getattr(S, f.name)) for f in FIELDS)


def test_the_kernel_writes_the_arrays_python_reads():
    c = make_controller("golden", seed=0)
    before = c.snapshot()
    c.run(SensorFrame(1.0, 2.0, 1.6, 3, "left"), 3000)
    after = c.snapshot()
    assert after["clock"][0] == 3000 and c.ticks == 3000
    changed = {k for k in before if not np.array_equal(before[k], after[k])}
    # receptors, terminals, membranes and activity move; the static wiring does not
    assert {"rec_phase", "tx", "ty", "nv", "act", "active"} <= changed
    assert not changed & {"t_src", "t_cls", "n_cls"}
    assert (c.state.t_src == T.static_tables()["t_src"]).all()
