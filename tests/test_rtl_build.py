"""The Verilated library's build settings, without building: the cache key covers the PGO
switch and its training, and the training schedule is fixed."""

from __future__ import annotations

import hdl.verilated.build as B


def test_digest_covers_pgo_and_its_training(monkeypatch):
    v = b"module controller; endmodule\n"
    on, off = B.library_digest(v, "-O3", True), B.library_digest(v, "-O3", False)
    assert on != off
    assert on == B.library_digest(v, "-O3", True)
    assert on != B.library_digest(v, "-O2", True)
    monkeypatch.setitem(B.PGO_TRAINING, "seed", B.PGO_TRAINING["seed"] + 1)
    assert B.library_digest(v, "-O3", True) != on
    assert B.library_digest(v, "-O3", False) == off      # without PGO the training is not used


def test_training_frames_are_fixed_and_in_range():
    a, b = list(B.training_frames()), list(B.training_frames())
    assert a == b and len(a) == B.PGO_TRAINING["steps"]
    lo, hi = B.PGO_TRAINING["hold"]
    changes = sum(x != y for x, y in zip(a, a[1:]))
    assert len(a) // hi <= changes <= len(a) // lo
    for d_left, d_front, d_right, sonar, follow in set(a):
        assert all(200 <= d <= 2000 for d in (d_left, d_front, d_right))
        assert 0 <= sonar < 16 and follow in (0, 1)
    assert len({f[4] for f in a}) == 2 and len({f[3] for f in a}) > 8
