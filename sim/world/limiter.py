"""The host's safety limiter: the part of a movement that would bring the body too close to
something the range sensors see is not driven.

A Pioneer's host software runs limiter actions under whatever steers it (ARIA's
``ArActionLimiterForwards`` stops forward motion when its range devices see an obstacle ahead);
here one runs under the SNN, between the controller's command and the wheels. Each physics step
it takes the laser's 361 beam ends and the 16 sonar readings (each at the end of its axis) as
obstacle points in the robot's frame, and predicts the body's motion over the next
``horizon_s`` for the commanded movement, then for the movement without its forward part, then
without its turn, then for standing still. It drives the first of these that keeps every point
``clearance_m`` or more from the body or, when a point is nearer than that already, no nearer
than the nearest is now (so the robot can still leave a wall it is close to); otherwise it stands.

The controller is told: the next frame's ``vetoed`` (`model.frame.SensorFrame`) says that the
command was not driven as commanded, and a learning movement the robot did not make is ended
unscored and cut (`model.blocks.learning`) rather than scored by (12)-(14) as if it had been
made. A partial veto (a forward+turn driven as the turn) counts as a veto. The sonars see behind the
laser only at 16 points, so a wall that the turning rear of the body meets between two sonar
axes can still be touched: the limiter makes collisions rarer, it does not rule them out, and
the summary counts both (``collisions``, ``limiter.vetoed_steps``).
"""

from __future__ import annotations

import math

import numpy as np

from model.frame import Move
from model.jit import cached_njit
from sim.world import pioneer
from sim.world.robot import positive_finite

__all__ = ["Limiter", "CLEARANCE_M", "HORIZON_S"]

# CHOICE: 2 cm, twice the sonars' noise: small, because the rear swings out 0.368 m from the axle
# in a turn and there is no reverse, so a wider margin can leave no movement allowed.
# 1 s of motion ahead: 0.1 m at the forward speed, 8.6 degrees at the turning rate.
CLEARANCE_M = 0.02
HORIZON_S = 1.0
_SAMPLES = 5            # predicted poses over the horizon
_STILL = int(Move.NONE)
_FORWARD, _LEFT, _RIGHT = int(Move.FORWARD), int(Move.LEFT), int(Move.RIGHT)
_REAR_M, _FRONT_M = pioneer.BODY_REAR_M, pioneer.BODY_FRONT_M   # the body outline, for numba
_HALF_WIDTH_M = pioneer.BODY_WIDTH_M / 2
_TOLERANCE_M = 0.001  # a movement along a wall keeps its gap to within rounding


@cached_njit("limiter")
def _nearest(pts, v, w, times):
    """The smallest distance from the points (n, 2) to the body at each pose the robot reaches at
    ``times`` (s) driving at (v, w) from the origin; 0 for a point inside the body."""
    best = np.inf
    for t in times:
        th = w * t
        if w != 0.0:
            x, y = v / w * np.sin(th), v / w * (1.0 - np.cos(th))
        else:
            x, y = v * t, 0.0
        c, s = np.cos(th), np.sin(th)
        for i in range(pts.shape[0]):
            dx, dy = pts[i, 0] - x, pts[i, 1] - y
            px, py = c * dx + s * dy, -s * dx + c * dy
            ex = max(-_REAR_M - px, px - _FRONT_M, 0.0)
            ey = max(abs(py) - _HALF_WIDTH_M, 0.0)
            best = min(best, np.sqrt(ex * ex + ey * ey))
    return best


@cached_njit("limiter")
def _first_safe(pts, twists, times, clearance, tolerance):
    """`Limiter.apply`'s decision on the reachable points ``pts``: the index of the first row
    (v, w) of ``twists`` (the candidates, a standing one marked by v = w = NaN) whose motion keeps
    the nearest point ``clearance`` away, or no nearer than it is now; -1 for none."""
    floor = min(clearance, _nearest(pts, 0.0, 0.0, np.zeros(1))) - tolerance
    for k in range(twists.shape[0]):
        v, w = twists[k, 0], twists[k, 1]
        if not np.isnan(v) and _nearest(pts, v, w, times) >= floor:
            return k
    return -1


@cached_njit("limiter")
def _decide(move, laser, sonar, laser_dir, laser_x, sonar_origin, sonar_dir, reach, sonar_reach,
            times, clearance, tolerance, forward_speed, turn_rate):
    """`Limiter.apply` compiled: the movement (a `Move` code) to drive for ``move``, given the
    ranges of the laser (beam directions ``laser_dir``, the scanner ``laser_x`` ahead of the
    axle) and of the sonars (axes from ``sonar_origin`` along ``sonar_dir``)."""
    if move == _STILL:
        return move
    if laser.min() > reach + laser_x and sonar.min() > sonar_reach:
        return move                 # nothing within reach: the common case, decided fast
    pts = np.empty((laser.shape[0] + sonar.shape[0], 2))
    n = 0
    for i in range(laser.shape[0]):                # the beam ends that a movement could reach
        px, py = laser_dir[i, 0] * laser[i] + laser_x, laser_dir[i, 1] * laser[i]
        if np.hypot(px, py) <= reach:
            pts[n, 0], pts[n, 1] = px, py
            n += 1
    for i in range(sonar.shape[0]):                # and the sonar axis ends
        px = sonar_origin[i, 0] + sonar_dir[i, 0] * sonar[i]
        py = sonar_origin[i, 1] + sonar_dir[i, 1] * sonar[i]
        if np.hypot(px, py) <= reach:
            pts[n, 0], pts[n, 1] = px, py
            n += 1
    if n == 0:
        return move
    # the candidates: the movement, without its forward part, without its turn
    candidates = (move, move & ~_FORWARD, move & _FORWARD)
    twists = np.empty((3, 2))
    for k in range(3):
        c = candidates[k]
        if c == _STILL:
            twists[k, 0], twists[k, 1] = np.nan, np.nan
        else:
            twists[k, 0] = forward_speed * ((c & _FORWARD) != 0)
            twists[k, 1] = turn_rate * (((c & _LEFT) != 0) - ((c & _RIGHT) != 0))
    k = _first_safe(pts[:n], twists, times, clearance, tolerance)
    return candidates[k] if k >= 0 else _STILL


class Limiter:
    """Vetoes the parts of a movement that would take the body within ``clearance_m`` of a sensed
    point within ``horizon_s`` (or, with a point already nearer, any nearer than it is now).

    Parameters (keyword-only)
    -------------------------
    forward_speed, turn_rate : the robot's, m/s and rad/s (``sim.world.robot.Robot``).
    clearance_m : margin around the body, default ``CLEARANCE_M``.
    horizon_s : how far ahead the motion is predicted, default ``HORIZON_S``."""

    def __init__(self, *, forward_speed: float, turn_rate: float, clearance_m: float = CLEARANCE_M,
                 horizon_s: float = HORIZON_S):
        self.forward_speed = positive_finite("forward_speed", forward_speed)
        self.turn_rate = positive_finite("turn_rate", turn_rate)
        self.clearance_m = positive_finite("clearance_m", clearance_m)
        self.horizon_s = positive_finite("horizon_s", horizon_s)
        reach = math.hypot(_REAR_M, _HALF_WIDTH_M)   # the rear corners, farthest from the axle
        self._reach = reach + self.clearance_m + self.forward_speed * self.horizon_s
        bearings = np.radians(np.linspace(pioneer.LASER_FIRST_DEG, pioneer.LASER_LAST_DEG,
                                          pioneer.LASER_BEAMS))
        self._laser_dir = np.column_stack([np.cos(bearings), np.sin(bearings)])
        heading = np.radians(pioneer.SONAR_POSES[:, 2])
        self._sonar_origin = np.ascontiguousarray(pioneer.SONAR_POSES[:, :2])
        self._sonar_dir = np.column_stack([np.cos(heading), np.sin(heading)])
        self._t = np.linspace(self.horizon_s / _SAMPLES, self.horizon_s, _SAMPLES)
        self._sonar_reach = self._reach + float(np.hypot(*self._sonar_origin.T).max())

    def gap(self, pts: np.ndarray) -> float:
        """The smallest distance (m) from the points (n, 2), robot frame, to the body; 0 inside."""
        return _nearest(pts, 0.0, 0.0, np.zeros(1))

    def compiled(self) -> tuple:
        """The arguments of `_decide` after ``move, laser, sonar``: what the compiled closed-loop
        step (`sim.step`) hands it."""
        return (self._laser_dir, pioneer.LASER_X_M, self._sonar_origin, self._sonar_dir,
                self._reach, self._sonar_reach, self._t, self.clearance_m, _TOLERANCE_M,
                self.forward_speed, self.turn_rate)

    def apply(self, move: Move, laser: np.ndarray, sonar: np.ndarray) -> Move:
        """The movement to drive for the controller's ``move`` given this step's ranges: the
        first of ``move``, ``move`` without FORWARD, ``move`` without its turn, that keeps the
        nearest point ``clearance_m`` away, or no nearer than it is now; else none."""
        return Move(_decide(int(move), np.asarray(laser, dtype=float),
                            np.asarray(sonar, dtype=float), *self.compiled()))
