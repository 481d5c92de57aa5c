"""numba's on-disk cache (`model.jit`): keyed to every source, found again by a new process."""

import subprocess
import sys

from model import jit

PROBE = """
from model.controller import GoldenController
from model.frame import SensorFrame, Side
c = GoldenController(seed=0)
c.tick(SensorFrame(2.0, 1.0, 1.0, 7, Side.RIGHT))
print(sum(c._run.stats.cache_hits.values()))
"""


def test_the_digest_follows_every_source_file(tmp_path, monkeypatch):
    for pkg in jit.SOURCES:
        (tmp_path / pkg / "sub").mkdir(parents=True)
        (tmp_path / pkg / "sub" / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(jit, "REPO", tmp_path)
    digests = []
    try:
        for pkg in jit.SOURCES:
            jit.source_digest.cache_clear()
            digests.append(jit.source_digest())
            (tmp_path / pkg / "sub" / "a.py").write_text(f"x = 2  # {pkg}\n")
        jit.source_digest.cache_clear()
        digests.append(jit.source_digest())
    finally:
        jit.source_digest.cache_clear()
    assert len(set(digests)) == len(digests), digests


def test_a_new_process_loads_the_compiled_kernel():
    """The second process finds the first one's kernel (a constants class that changed from
    one process to the next, or a closure over compiled functions, would miss it)."""
    runs = [subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                           cwd=jit.REPO, check=True) for _ in range(2)]
    assert int(runs[1].stdout.split()[-1]) >= 1, [r.stdout for r in runs]
