"""Command-line validation shared by the entry points (``python -m sim``, ``sim.research.evaluate``,
``fpga.build``): a user error is one line on stderr naming the bad value, exit status 2, no
traceback, and it is found before any run starts."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

__all__ = ["Parser", "duration", "finite", "non_negative", "positive_int", "arena", "writable_dir",
           "fail"]


class Parser(argparse.ArgumentParser):
    """An `argparse.ArgumentParser` whose errors are one line (``prog: error: ...``), exit 2."""

    def error(self, message):
        fail(self.prog, message)

    def parsed(self, option: str, parse, value):
        """``parse(value)`` for the value of ``option``; a ValueError is the user's error,
        reported as ``option: message``."""
        try:
            return parse(value)
        except ValueError as e:
            self.error(f"{option}: {e}")


def fail(prog: str, message: str):
    """Print ``prog: error: message`` (one line) and exit with status 2."""
    sys.stderr.write(f"{prog}: error: {' '.join(str(message).split())}\n")
    sys.exit(2)


def converted(convert, text: str, fallback):
    """``convert(text)``, or ``fallback`` when text is not in convert's form (a ValueError)."""
    try:
        return convert(text)
    except ValueError:
        return fallback


def finite(text: str) -> float:
    """A finite number (argparse type)."""
    value = converted(float, text, None)
    if value is None:
        raise argparse.ArgumentTypeError(f"must be a number, not {text!r}")
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
    return value


def non_negative(text: str) -> float:
    """A finite number >= 0 (argparse type)."""
    value = finite(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative number, not {text!r}")
    return value


def positive_int(text: str) -> int:
    """A whole number >= 1 (argparse type)."""
    value = converted(int, text, 0)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive whole number, not {text!r}")
    return value


def seed_list(text: str) -> list[int]:
    """Comma-separated distinct non-negative integers (``--seeds 0,1,2``)."""
    seeds = converted(lambda t: [int(v) for v in t.split(",")], text, None)
    if seeds is None:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, not {text!r}")
    if any(v < 0 for v in seeds) or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected distinct non-negative integers, not {text!r}")
    return seeds


def duration(text: str) -> float:
    """A finite, positive number of seconds (argparse type)."""
    value = converted(float, text, math.nan)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite positive number of seconds, "
                                         f"not {text!r}")
    return value


def arena(text: str) -> str:
    """A shipped arena's name or a readable, valid arena file (argparse type); the name or path
    is kept, as the runs load it themselves."""
    from sim.world.arena import load_arena
    try:
        load_arena(text)
    except ValueError as err:          # sim.world.arena.ArenaError: the message names the file
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def writable_dir(text: str) -> Path:
    """A folder that exists or can be created, and can be written (argparse type): created
    now and tried with a temporary file, so a run never fails at its end for its output."""
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-test-"):
            pass
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise argparse.ArgumentTypeError(f"cannot write to {text!r}: {reason}") from None
    if not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"cannot write to {text!r}")
    return path
