"""What crosses the controller's boundary: the sensor frame in, the motor command out.

A sensor frame is what the robot hands the SNN once per tick: the three laser region minima
(Fig. 18), the index of the sonar with the smallest reading (Fig. 17, used by (8) and (13)) and
the internal decision, the side to follow (Fig. 11). The controller answers with a movement:
the set of layer-5 neurons (forward, left turn, right turn) whose command is latched (Sec. III-E).
A host whose safety layer changed the last command before the wheels says so (``vetoed``), so
that a learning movement the robot did not make is not scored (`model.blocks.learning`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Side", "Move", "SensorFrame", "D_MAX_M", "N_SONARS", "N_FRAME", "VETOED"]

D_MAX_M = 2.0   # m; "distances greater than 2 m ... set to 2 m" (Sec. IV)
N_SONARS = 16   # Fig. 17
N_FRAME = 6     # an encoded frame: d_left, d_front, d_right, closest sonar, follow, vetoed
VETOED = 5      # the index of vetoed in it


class Side(enum.IntEnum):
    """The internal decision: which side of the robot the wall is to be kept on (Fig. 11)."""
    LEFT = 0
    RIGHT = 1

    @classmethod
    def parse(cls, value: "Side | str | int") -> "Side":
        if isinstance(value, Side):
            return value
        if isinstance(value, str) and value.lower() in ("left", "right"):
            return cls.LEFT if value.lower() == "left" else cls.RIGHT
        if isinstance(value, int) and not isinstance(value, bool) and value in (0, 1):
            return cls(value)
        raise ValueError(f"follow side must be 'left' or 'right', not {value!r}")


class Move(enum.IntFlag):
    """Motor command: the layer-5 neurons that drive the wheels (Sec. III-E).

    Bit 0 forward, bit 1 left turn, bit 2 right turn; the five movements of the paper are
    FORWARD, LEFT, RIGHT, FORWARD | LEFT and FORWARD | RIGHT. NONE is "not yet decided"."""
    NONE = 0
    FORWARD = 1
    LEFT = 2
    RIGHT = 4

    @property
    def label(self) -> str:
        if self == Move.NONE:
            return "none"
        return "+".join(m.name.lower() for m in (Move.FORWARD, Move.LEFT, Move.RIGHT) if m in self)


def _distance(name: str, value: float) -> float:
    try:
        d = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number of metres, not {value!r}") from None
    if math.isnan(d) or math.isinf(d):
        raise ValueError(f"{name} must be a finite distance, not {d!r}")
    if d < 0.0:
        raise ValueError(f"{name} must not be negative, not {d!r} m")
    return min(d, D_MAX_M)


@dataclass(frozen=True)
class SensorFrame:
    """One tick's sensor input. Distances in metres (clamped to 2 m), sonar index 0-15.

    ``vetoed``: the movement the controller answered the previous frame with was not driven as
    commanded (a safety layer between the command and the wheels changed it); it concerns the
    first tick of this frame. Construction validates: a NaN, infinite or negative distance, a
    sonar index outside 0-15, an unknown follow side or a ``vetoed`` that is not a bool raises
    an error naming the value."""
    d_left: float
    d_front: float
    d_right: float
    closest_sonar: int
    follow: Side
    vetoed: bool = False

    def __post_init__(self):
        for name in ("d_left", "d_front", "d_right"):
            object.__setattr__(self, name, _distance(name, getattr(self, name)))
        s = self.closest_sonar
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < N_SONARS:
            raise ValueError(f"closest_sonar must be an integer 0-{N_SONARS - 1}, not {s!r}")
        object.__setattr__(self, "follow", Side.parse(self.follow))
        if not isinstance(self.vetoed, (bool, np.bool_)):
            raise ValueError(f"vetoed must be True or False, not {self.vetoed!r}")
        object.__setattr__(self, "vetoed", bool(self.vetoed))

    @property
    def d_side(self) -> float:
        """Distance on the wall-follow side (dleft or dright, Fig. 18)."""
        return self.d_left if self.follow == Side.LEFT else self.d_right
