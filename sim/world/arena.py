"""Arenas: wall segments, a start pose and the side to follow, read from plain JSON files.

A file looks like this (lengths in metres, the heading in degrees counter-clockwise from +x)::

    {
      "description": "free text, optional",
      "walls": [[x1, y1, x2, y2], ...],
      "start": {"x": 2.0, "y": 1.0, "heading_deg": 0.0},
      "follow": "right",
      "regions": {"name": [x_min, y_min, x_max, y_max], ...}
    }

``regions`` (optional) are named boxes the measures report on, e.g. the cul-de-sacs of exp3:
whether the robot entered each and left it again.

``load_arena`` takes the name of a shipped arena (a file in ``sim/world/arenas/``) or the path of a
file of one's own, and refuses, with a message naming the problem, a file that is not of this
form, an unknown name, a start pose whose body is within ``MIN_START_CLEARANCE_M`` of a wall (or
inside one), and a start that is not enclosed (a ray from it that meets no wall).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model.frame import Side
from sim.world.clearance import box_clearance
from sim.world.geometry import Walls, cast_rays

__all__ = ["Arena", "ArenaError", "load_arena", "parse_arena", "known_arenas", "ARENA_DIR",
           "MIN_START_CLEARANCE_M"]

ARENA_DIR = Path(__file__).with_name("arenas")
MIN_START_CLEARANCE_M = 0.1   # the robot body must start at least this far from every wall
_ENCLOSURE_RAYS = 720         # rays from the start point that must all meet a wall
_KEYS = {"description", "walls", "start", "follow", "regions"}
_START_KEYS = {"x", "y", "heading_deg"}


class ArenaError(ValueError):
    """An arena file or name that cannot be used; the message names the problem."""


@dataclass(frozen=True)
class Arena:
    """A loaded, validated arena. ``start`` is ``(x_m, y_m, heading_rad)``."""
    name: str
    description: str
    walls: Walls
    start: tuple[float, float, float]
    follow: Side
    regions: dict = field(default_factory=dict)   # name -> (x_min, y_min, x_max, y_max)

    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of all wall ends."""
        seg = self.walls.segments
        xs, ys = seg[:, [0, 2]], seg[:, [1, 3]]
        return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


def known_arenas() -> list[str]:
    """Names of the arenas shipped in ``sim/world/arenas/``."""
    return sorted(p.stem for p in ARENA_DIR.glob("*.json"))


def load_arena(name_or_path: str | Path) -> Arena:
    """Load a shipped arena by name (``"exp1"``) or any arena file by path, validated."""
    text = str(name_or_path)
    if text.endswith(".json") or "/" in text or "\\" in text:
        path = Path(text)
        if not path.is_file():
            raise ArenaError(f"arena file {text!r} does not exist")
    else:
        path = ARENA_DIR / f"{text}.json"
        if not path.is_file():
            raise ArenaError(f"unknown arena {text!r}; known arenas: {', '.join(known_arenas())}")
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as err:
        raise ArenaError(f"arena file {str(path)!r} cannot be read: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ArenaError(f"arena file {str(path)!r} is not UTF-8 text: byte 0x{text_byte(err)} "
                         f"at offset {err.start}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ArenaError(f"arena file {str(path)!r} is not valid JSON: {err}") from None
    return parse_arena(data, name=path.stem, where=str(path))


def text_byte(err: UnicodeDecodeError) -> str:
    """The first byte that failed to decode, in hex."""
    return f"{err.object[err.start]:02X}"


def parse_arena(data, *, name: str, where: str) -> Arena:
    """Validate the decoded JSON ``data`` of an arena file; ``where`` names it in messages."""
    if not isinstance(data, dict):
        raise ArenaError(f"{where}: an arena must be a JSON object, not {type(data).__name__}")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ArenaError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(_KEYS)}")
    missing = sorted({"walls", "start", "follow"} - set(data))
    if missing:
        raise ArenaError(f"{where}: missing key(s) {missing}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ArenaError(f"{where}: description must be a string, not {description!r}")
    walls = _walls(data["walls"], where)
    start = _start(data["start"], where)
    try:
        follow = Side.parse(data["follow"])
    except ValueError as err:
        raise ArenaError(f"{where}: {err}") from None
    _check_start(walls, start, where)
    regions = _regions(data.get("regions", {}), where)
    return Arena(name=name, description=description, walls=walls, start=start, follow=follow,
                 regions=regions)


def _regions(raw, where: str) -> dict:
    if not isinstance(raw, dict):
        raise ArenaError(f"{where}: regions must be an object of name: [x_min, y_min, x_max, y_max],"
                         f" not {raw!r}")
    out = {}
    for name, box in raw.items():
        if not isinstance(box, list) or len(box) != 4:
            raise ArenaError(f"{where}: region {name!r} must be [x_min, y_min, x_max, y_max], "
                             f"not {box!r}")
        x0, y0, x1, y1 = (_number(v, f"region {name!r} coordinate", where) for v in box)
        if not (x0 < x1 and y0 < y1):
            raise ArenaError(f"{where}: region {name!r} must have x_min < x_max and "
                             f"y_min < y_max, not {box!r}")
        out[name] = (x0, y0, x1, y1)
    return out


def _number(value, what: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ArenaError(f"{where}: {what} must be a finite number, not {value!r}")
    return float(value)


def _walls(raw, where: str) -> Walls:
    if not isinstance(raw, list) or not raw:
        raise ArenaError(f"{where}: walls must be a non-empty list of [x1, y1, x2, y2], "
                         f"not {raw!r}")
    rows = []
    for i, seg in enumerate(raw):
        if not isinstance(seg, list) or len(seg) != 4:
            raise ArenaError(f"{where}: wall {i} must be [x1, y1, x2, y2], not {seg!r}")
        row = [_number(v, f"wall {i} coordinate", where) for v in seg]
        if row[0] == row[2] and row[1] == row[3]:
            raise ArenaError(f"{where}: wall {i} has zero length: {seg!r}")
        rows.append(row)
    return Walls(rows)


def _start(raw, where: str) -> tuple[float, float, float]:
    if not isinstance(raw, dict) or set(raw) != _START_KEYS:
        raise ArenaError(f"{where}: start must be an object with keys {sorted(_START_KEYS)}, "
                         f"not {raw!r}")
    x, y, heading = (_number(raw[k], f"start {k}", where) for k in ("x", "y", "heading_deg"))
    return x, y, math.radians(heading)


def _check_start(walls: Walls, start: tuple[float, float, float], where: str) -> None:
    clearance = box_clearance(walls, start)
    if clearance < MIN_START_CLEARANCE_M:
        state = "overlaps a wall" if clearance == 0.0 else f"is {clearance:.3f} m from a wall"
        raise ArenaError(f"{where}: at the start pose x={start[0]}, y={start[1]} the robot body "
                         f"{state}; it must start at least {MIN_START_CLEARANCE_M} m clear")
    angles = np.linspace(0.0, 2 * np.pi, _ENCLOSURE_RAYS, endpoint=False)
    dirs = np.column_stack([np.cos(angles), np.sin(angles)])
    dist = cast_rays(walls, np.array([start[:2]]), dirs, np.inf)
    if np.isinf(dist).any():
        open_deg = math.degrees(angles[int(np.argmax(np.isinf(dist)))])
        raise ArenaError(f"{where}: the start x={start[0]}, y={start[1]} is not enclosed: "
                         f"a ray at {open_deg:.1f} degrees meets no wall")
