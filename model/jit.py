"""numba's on-disk cache, keyed to the project's sources.

numba's own cache notices a change of the compiled function's file only: a compiled function
keeps the values of the globals and the code of the functions it inlined from other files
(the blocks, the arithmetic, the topology tables). `cached_njit` puts its cache under
``build/numba/<digest>/``, where the digest covers every Python source of the packages
`SOURCES`, so any edit to them compiles afresh, once, and every later process (test workers,
the cocotb golden workers, the simulator) loads the compiled code instead of compiling it
again (about 25 s for each kernel on the 2-core machine).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
from pathlib import Path

import numba
from numba import njit

REPO = Path(__file__).resolve().parent.parent
SOURCES = ("model", "hdl", "sim")     # the packages whose numba code is cached
CACHE_ROOT = REPO / "build" / "numba"


@functools.cache
def source_digest() -> str:
    """SHA-256 (first 16 hex digits) of the paths and contents of every .py file of SOURCES."""
    h = hashlib.sha256()
    for pkg in SOURCES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            h.update(str(path.relative_to(REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cached_njit(name: str):
    """A decorator: ``njit(cache=True)`` with the cache in CACHE_ROOT / source_digest() / name.
    One name per compiled function, and per variant of one (the kernel's two arithmetics), so
    that two variants of the same code and argument types never share an entry."""
    def decorate(fn):
        previous = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(CACHE_ROOT / source_digest() / name)
        try:
            return njit(cache=True)(fn)   # the cache's location is fixed here
        finally:
            numba.config.CACHE_DIR = previous
    return decorate


def generated_module(name: str, source: str):
    """The module of generated ``source``, kept as ``<cache>/<name>/generated.py`` so that numba
    can cache what it compiles from it (numba's cache needs a source file, and a file rewritten
    with the same text would look changed to it: it is written only when missing)."""
    path = CACHE_ROOT / source_digest() / name / "generated.py"
    if not path.exists() or path.read_text() != source:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)      # atomic: parallel test workers may write it together
    module_name = f"_generated_{name}_{source_digest()}"
    if module_name not in sys.modules:     # importable by name: numba's cache reimports it
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
    return sys.modules[module_name]
