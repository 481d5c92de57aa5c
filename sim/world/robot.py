"""The Pioneer 3-DX as a dynamic pymunk body driven by the controller's movement commands.

The body is a 9 kg rectangle (``sim.world.pioneer``) whose centre of gravity is the centre of
rotation, so that a turn pivots about the axle midpoint. It is driven like the paper's robot, at
constant speed (Sec. IV): each physics step ``drive`` sets the body's velocity and angular velocity
from the command, and because the body is dynamic, with mass, the walls still stop it.

Movement mapping (v forward speed, w turning rate)::

    FORWARD -> (v, 0)      LEFT -> (0, +w)            RIGHT -> (0, -w)
    FORWARD|LEFT -> (v, +w)    FORWARD|RIGHT -> (v, -w)    NONE -> (0, 0)

that is, the layer-5 commands add up as wheel commands do: ``(v * FORWARD, w * (LEFT - RIGHT))``.
So LEFT|RIGHT, not one of the paper's five movements but a latch state the controller can be in
before it has learned, turns not at all: "both turns cancel each other" (Sec. III-F).
"""

from __future__ import annotations

import math

import pymunk

from model.frame import Move
from sim.world import pioneer

__all__ = ["Robot", "FORWARD_SPEED_M_S", "TURN_RATE_RAD_S", "ROBOT_COLLISION_TYPE",
           "positive_finite"]

# The paper drives the wheels at one constant speed but does not give it; these are our choice,
# well inside MobileSim's limits of 1.0 m/s and 1.74 rad/s. Slow, because a change of the side
# distance takes the SNN seconds to reach layer 4 (sim.research.step_response): at 0.05 m/s the
# robot moves about 0.1-0.25 m in that time, and the rule-based reference driving the wanted
# table on the layer-4 winners keeps the band (docs/learning.md). The learning epoch
# (LearningParams.epoch_ms) is set to match (the `epoch` row of docs/model.md's ablation). The
# turn is quick enough to shorten the passes round a wall's free end, where the side region
# reads 2 m until the end comes back into the laser's field (docs/learning.md, "A learning
# movement starts on a settled winner"); with forward it drives an arc of 0.5 m.
FORWARD_SPEED_M_S = 0.05
TURN_RATE_RAD_S = 0.1
ROBOT_COLLISION_TYPE = 1


def positive_finite(name: str, value) -> float:
    """``value`` as a float, or a ValueError naming ``name`` and the value if it is not a positive
    finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, not {value!r}")
    return float(value)


class Robot:
    """A P3-DX body added to ``space`` at ``pose = (x_m, y_m, heading_rad)``.

    Parameters (keyword-only)
    -------------------------
    pose : the start pose.
    forward_speed : m/s, default ``FORWARD_SPEED_M_S``.
    turn_rate : rad/s, default ``TURN_RATE_RAD_S``."""

    def __init__(self, space: pymunk.Space, *, pose: tuple[float, float, float],
                 forward_speed: float = FORWARD_SPEED_M_S, turn_rate: float = TURN_RATE_RAD_S):
        self._forward_speed = positive_finite("forward_speed", forward_speed)
        self._turn_rate = positive_finite("turn_rate", turn_rate)
        self._twist = {code: (self._forward_speed * bool(code & Move.FORWARD),
                              self._turn_rate * (bool(code & Move.LEFT) - bool(code & Move.RIGHT)))
                       for code in range(8)}
        front, rear, half = pioneer.BODY_FRONT_M, pioneer.BODY_REAR_M, pioneer.BODY_WIDTH_M / 2
        corners = [(-rear, -half), (front, -half), (front, half), (-rear, half)]
        self.body = pymunk.Body(pioneer.MASS_KG, pymunk.moment_for_poly(pioneer.MASS_KG, corners))
        self.body.position = pose[0], pose[1]
        self.body.angle = pose[2]
        self.shape = pymunk.Poly(self.body, corners)
        self.shape.collision_type = ROBOT_COLLISION_TYPE
        self.shape.elasticity = 0.0
        self.shape.friction = 0.0      # a robot pressed against a wall slides along it
        space.add(self.body, self.shape)

    @property
    def forward_speed(self) -> float:
        return self._forward_speed

    @property
    def turn_rate(self) -> float:
        return self._turn_rate

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x_m, y_m, heading_rad)`` of the centre of rotation."""
        p = self.body.position
        return p.x, p.y, self.body.angle

    def twist(self, move: Move) -> tuple[float, float]:
        """``(v_m_s, w_rad_s)`` for ``move``; refuses anything but the three layer-5 bits."""
        try:
            return self._twist[move]
        except KeyError:
            raise ValueError(f"motor command must be a Move of FORWARD, LEFT and RIGHT bits, "
                             f"not {move!r}") from None

    def drive(self, move: Move) -> None:
        """Set the body's velocity for the coming physics step from the motor command."""
        v, w = self.twist(move)
        heading = self.body.angle
        self.body.velocity = v * math.cos(heading), v * math.sin(heading)
        self.body.angular_velocity = w
