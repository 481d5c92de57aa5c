"""The pymunk world: the arena's walls as static segments, the robot, and its collision count.

A collision is an episode of contact: it is counted when the robot starts touching a wall while
touching none (pymunk's ``begin`` callback, via ``space.on_collision``), so sliding from one wall
segment onto the next, or pressing into a corner, is one collision, and every new contact after
the robot has come free is another.
"""

from __future__ import annotations

import pymunk

from sim.world.arena import Arena
from sim.world.robot import FORWARD_SPEED_M_S, ROBOT_COLLISION_TYPE, TURN_RATE_RAD_S, Robot

__all__ = ["World", "WALL_COLLISION_TYPE"]

WALL_COLLISION_TYPE = 2
_COLLISION_SLOP_M = 0.001   # pymunk's default (0.1) is meant for pixels: 10 cm of overlap here
# The robot's velocity is set before each step and pymunk integrates positions first, so every
# step pushed into a wall sinks the body one step's travel (1 mm at 0.1 m/s, 10 ms) into it. A
# collision bias of 0 pushes the whole overlap beyond the slop out again within the step (the
# default, 0.0018 left after a second, lets it settle 3.4 cm deep); overlap stays below ~3 mm.
_COLLISION_BIAS = 0.0


class World:
    """An arena with the robot at its start pose.

    Parameters (keyword-only): ``forward_speed`` (m/s) and ``turn_rate`` (rad/s), passed to
    ``Robot``."""

    def __init__(self, arena: Arena, *, forward_speed: float = FORWARD_SPEED_M_S,
                 turn_rate: float = TURN_RATE_RAD_S):
        self.arena = arena
        self.space = pymunk.Space()
        self.space.gravity = 0.0, 0.0
        self.space.collision_slop = _COLLISION_SLOP_M
        self.space.collision_bias = _COLLISION_BIAS
        for x1, y1, x2, y2 in arena.walls.segments.tolist():
            wall = pymunk.Segment(self.space.static_body, (x1, y1), (x2, y2), 0.0)
            wall.collision_type = WALL_COLLISION_TYPE
            wall.elasticity = 0.0
            wall.friction = 0.0
            self.space.add(wall)
        self.robot = Robot(self.space, pose=arena.start, forward_speed=forward_speed,
                           turn_rate=turn_rate)
        self._touching = 0
        self._collisions = 0
        self.space.on_collision(ROBOT_COLLISION_TYPE, WALL_COLLISION_TYPE,
                                begin=self._begin, separate=self._separate)

    def _begin(self, arbiter, space, data) -> None:
        if self._touching == 0:
            self._collisions += 1
        self._touching += 1

    def _separate(self, arbiter, space, data) -> None:
        self._touching -= 1

    @property
    def collisions(self) -> int:
        """Contact episodes with the walls so far."""
        return self._collisions

    def step(self, dt: float) -> None:
        """Advance the physics by ``dt`` seconds."""
        self.space.step(dt)
