"""The closed loop: sensors -> controller -> wheels, one physics and sensing period at a time.

Each period (default 10 ms) the robot senses the walls from its current pose, hands the
controller one ``SensorFrame`` for ``period_ms`` ticks of its own 1 ms clock (``run(frame,
n_ticks)``), sets its wheel speeds from the motor command that comes back, and the physics
advances one period. The trajectory row of step ``k`` is the pose at ``t = k * period``, what was
sensed there and the command then chosen (applied during ``[t, t + period)``).

Determinism: the only random draws of the simulator are its sensor noise, from
``numpy.random.default_rng(SeedSequence(seed).spawn(1)[0])``, a stream independent of the
controller's own ``seed``; pymunk is deterministic for the same inputs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np
from tqdm import tqdm

from model.controller import Controller as ModelController
from model.frame import Move, SensorFrame, Side
from sim.backends.oracle import REFERENCES, make_oracle
from sim.metrics import (BAND_M, LAST_WINDOW_S, in_band_fraction, longest_stay, move_fractions,
                         out_of_band_fractions, path_length, region_visit)
from sim.probe import learning_probe
from sim.step import CompiledStep
from sim.wanted import learned_as_wanted
from sim.world.arena import Arena, load_arena
from sim.world.clearance import MinClearance
from sim.world.laser import side_all_round
from sim.world.limiter import Limiter
from sim.world.physics import World
from sim.world.robot import FORWARD_SPEED_M_S, TURN_RATE_RAD_S
from sim.world.scan import Scanner
from sim.world.sensors import Sensors

__all__ = ["Controller", "RunResult", "run_experiment", "controller_for", "sensor_rng", "BACKENDS"]

_PROGRESS_EVERY = 1000   # steps between progress-bar updates
DISTANCE_TO_WALL = "laser region minimum on the follow side, as sensed, clamped at 2 m"
DISTANCE_ALL_ROUND = ("nearest wall point on the follow side from the laser, -180 to -30 degrees "
                      "following right, 30 to 180 following left (behind the laser's field "
                      "too), by the arena's geometry, clamped at 2 m")
BACKENDS = ("float", "golden", "rtl", "board") + REFERENCES


class Controller(Protocol):
    """What the loop needs of a controller (``model.controller.make_controller`` makes one).
    One that also has ``ticks`` (the ticks it has run) can continue a network across runs."""

    def run(self, frame: SensorFrame, n_ticks: int) -> Move: ...
    def stats(self) -> dict: ...


def controller_for(backend: str, *, seed: int) -> Controller:
    """The project's controller for ``backend`` (one of ``BACKENDS``): "float" or "golden" from
    ``model.controller``, "rtl" the Verilated controller RTL (``hdl.verilated.rtl``, built into
    build/rtl/ on first use), "board" an FPGA board on $SNN_BOARD_PORT (``sim.backends.board``),
    and the rule-based references of ``sim.backends.oracle`` (`REFERENCES`)."""
    if backend in ("float", "golden"):
        from model.controller import make_controller
        return make_controller(backend, seed=seed)
    if backend == "rtl":
        from hdl.verilated.build import DEFAULT_DESIGN
        from hdl.verilated.rtl import RtlController
        return RtlController(design=replace(DEFAULT_DESIGN, seed=seed))
    if backend == "board":
        from sim.backends.board import BoardController
        return BoardController.from_env()
    if backend in REFERENCES:
        return make_oracle(backend, seed=seed)
    raise ValueError(f"unknown controller backend {backend!r}; known: {', '.join(BACKENDS)}")


def sensor_rng(seed: int) -> np.random.Generator:
    """The generator of the simulator's sensor noise for a run with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


@dataclass
class RunResult:
    """A finished run: the per-step trajectory, its measures and the controller's stats.

    Arrays have one entry per physics step; ``heading_rad`` is unwrapped, ``move`` holds the
    controller's ``Move`` codes, ``driven`` what the wheels drove (``move`` less what the safety
    limiter, ``sim.world.limiter``, vetoed). ``timing_s`` splits ``wall_seconds`` into sensing (ray
    casts and noise), controller, limiter, physics (pymunk) and the rest (clearance,
    bookkeeping); for a model controller run through `sim.step` the first three are one
    compiled call, "step"."""
    arena: Arena
    backend: str
    seed: int
    period_ms: int
    forward_speed: float
    turn_rate: float
    time_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading_rad: np.ndarray
    move: np.ndarray
    driven: np.ndarray
    d_left: np.ndarray
    d_front: np.ndarray
    d_right: np.ndarray
    closest_sonar: np.ndarray
    collisions: int
    min_clearance_m: float
    limiter: bool
    front_offset_m: float
    wall_seconds: float
    timing_s: dict[str, float]
    stats: dict = field(repr=False)
    start_tick: int = 0      # the controller's tick count when the run began (a network that
                             # continues a previous run, as exp2 continues exp1's, starts past 0)
    l4_learning: np.ndarray | None = None   # per step (l4_active, learning) of sim.probe; None:
                                            # the backend does not report them

    @property
    def steps(self) -> int:
        return int(self.time_s.size)

    @property
    def model_seconds(self) -> float:
        return self.steps * self.period_ms / 1000.0

    @property
    def d_follow(self) -> np.ndarray:
        """Distance to the wall: the laser region minimum on the follow side (m, <= 2)."""
        return self.d_left if self.arena.follow == Side.LEFT else self.d_right

    @property
    def d_follow_all_round(self) -> np.ndarray:
        """Distance to the wall with the sector behind the laser's field counted
        (`sim.world.laser.side_all_round`: m, <= 2)."""
        return side_all_round(self.arena.walls, self.x, self.y, self.heading_rad,
                              self.arena.follow)

    def summary(self) -> dict:
        """The measures written to ``summary.json``."""
        last = self.time_s >= self.model_seconds - LAST_WINDOW_S
        return {
            "arena": self.arena.name,
            "backend": self.backend,
            "seed": self.seed,
            "follow": self.arena.follow.name.lower(),
            "model_seconds": self.model_seconds,
            "wall_seconds": self.wall_seconds,
            "period_ms": self.period_ms,
            "steps": self.steps,
            "forward_speed_m_s": self.forward_speed,
            "turn_rate_rad_s": self.turn_rate,
            "distance_to_wall": DISTANCE_TO_WALL,
            "front_offset_m": self.front_offset_m,
            "band_m": list(BAND_M),
            "in_band_fraction": in_band_fraction(self.d_follow),
            "in_band_fraction_last_500s": in_band_fraction(self.d_follow[last]),
            "out_of_band_last_500s": out_of_band_fractions(self.d_follow[last]),
            "distance_to_wall_all_round": DISTANCE_ALL_ROUND,
            "in_band_fraction_last_500s_all_round": in_band_fraction(
                self.d_follow_all_round[last]),
            "collisions": self.collisions,
            "limiter": {"on": self.limiter,
                        "vetoed_steps": int(np.count_nonzero(self.move != self.driven)),
                        "vetoed_steps_last_500s": int(np.count_nonzero(
                            (self.move != self.driven)[last]))},
            "min_clearance_m": self.min_clearance_m,
            "path_length_m": path_length(self.x, self.y),
            "path_length_last_500s_m": path_length(self.x[last], self.y[last]),
            "longest_stay_last_500s_s": longest_stay(self.time_s[last], self.x[last],
                                                     self.y[last]),
            "move_fractions": move_fractions(self.move),
            "timing_s": dict(self.timing_s),
            "regions": {name: region_visit(self.time_s, self.x, self.y, box)
                        for name, box in self.arena.regions.items()},
            "layer_counts": self.stats["layer_counts"],
            "learned": self.stats["learned"],
            "learned_as_wanted": learned_as_wanted(self.stats["learned"], self.arena.follow),
        }


def _period(period_ms) -> int:
    if isinstance(period_ms, bool) or not isinstance(period_ms, int) or period_ms < 1:
        raise ValueError(f"period_ms must be a positive whole number of 1 ms ticks, "
                         f"not {period_ms!r}")
    return period_ms


def run_experiment(arena: Arena | str | Path, controller: str | Controller, *, duration_s: float,
                   seed: int, period_ms: int = 10, forward_speed: float = FORWARD_SPEED_M_S,
                   turn_rate: float = TURN_RATE_RAD_S, sensors: Sensors | None = None,
                   limiter: bool | Limiter = True, progress: bool = False,
                   compiled_step: bool = True) -> RunResult:
    """Run the robot in ``arena`` (an ``Arena``, a name or a path) for ``duration_s`` model seconds.

    ``controller`` is a backend name ("float", "golden", "rtl": made by ``controller_for`` with
    ``seed``) or an object with ``run(frame, n_ticks) -> Move`` and ``stats() -> dict``, whose
    stats must hold "layer_counts" and "learned"; its ``ticks``, if it has them, when the run
    starts are ``start_tick`` (the first tick of this run's ``ase_log``). ``seed`` also seeds the
    sensor noise. ``limiter``: True, a ``sim.world.limiter.Limiter`` at the robot's speeds between
    the command and the wheels; a ``Limiter`` of the caller's; False, none (the command drives the
    wheels). ``compiled_step``: a float or golden controller runs through `sim.step` (one
    compiled call a step; the same trajectory as without, faster)."""
    arena = arena if isinstance(arena, Arena) else load_arena(arena)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    period_ms = _period(period_ms)
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) \
            or not duration_s > 0:
        raise ValueError(f"duration_s must be a positive number of seconds, not {duration_s!r}")
    n_steps = int(round(duration_s * 1000 / period_ms))
    if n_steps < 1:
        raise ValueError(f"duration_s={duration_s!r} is shorter than one period of {period_ms} ms")
    if isinstance(controller, str):
        backend, controller = controller, controller_for(controller, seed=seed)
    else:
        backend = getattr(controller, "backend", type(controller).__name__)
    sensors = sensors if sensors is not None else Sensors()
    world = World(arena, forward_speed=forward_speed, turn_rate=turn_rate)
    if limiter is True:
        limiter = Limiter(forward_speed=forward_speed, turn_rate=turn_rate)
    elif limiter is not False and not isinstance(limiter, Limiter):
        raise TypeError("limiter must be True, False or a sim.world.limiter.Limiter, "
                        f"not {limiter!r}")
    scanner = Scanner(sensors, arena.walls, sensor_rng(seed))
    start_tick = int(getattr(controller, "ticks", 0))
    walls, robot, follow, dt = arena.walls, world.robot, arena.follow, period_ms / 1000.0
    clearance = MinClearance(walls)

    probe = learning_probe(controller, follow)
    probes = []
    compiled = None
    if isinstance(controller, ModelController) and compiled_step:
        compiled = CompiledStep(controller, scanner, limiter or None, period_ms=period_ms,
                                follow=int(follow), n_steps=n_steps,
                                forward_speed=robot.forward_speed, turn_rate=robot.turn_rate)
        spent = dict.fromkeys(("step", "physics"), 0.0)
    else:
        poses, readings, moves, drives = [], [], [], []     # one entry per step
        spent = dict.fromkeys(("sensing", "controller", "limiter", "physics"), 0.0)
    clock = time.perf_counter
    start = clock()
    with tqdm(total=n_steps, disable=not progress, unit="step", desc=f"{arena.name}-{backend}",
              mininterval=1.0) as bar:
        for k in range(n_steps):
            pose = robot.pose
            if compiled:
                t0 = clock()
                driven = compiled(k, pose)
                t3 = clock()
                spent["step"] += t3 - t0
            else:
                t0 = clock()
                reading = scanner.read(pose)
                t1 = clock()
                vetoed = bool(moves) and moves[-1] != drives[-1]   # the last command not driven
                move = controller.run(SensorFrame(reading.d_left, reading.d_front,
                                                  reading.d_right, reading.closest_sonar, follow,
                                                  vetoed), period_ms)
                t2 = clock()
                driven = limiter.apply(move, reading.laser, reading.sonar) if limiter else move
                t3 = clock()
                spent["sensing"] += t1 - t0
                spent["controller"] += t2 - t1
                spent["limiter"] += t3 - t2
                poses.append(pose)
                readings.append(reading[:4])
                moves.append(move)
                drives.append(driven)
            robot.drive(driven)
            world.step(dt)
            spent["physics"] += clock() - t3
            clearance.update(pose)
            if probe:
                probes.append(probe())
            if k % _PROGRESS_EVERY == _PROGRESS_EVERY - 1:
                bar.update(_PROGRESS_EVERY)
        bar.update(n_steps - bar.n)
    wall_seconds = clock() - start
    spent["other"] = wall_seconds - sum(spent.values())
    if compiled:
        pose_log, sense_log = compiled.poses, compiled.sensed
        move_log, driven_log = compiled.moves, compiled.drives
    else:
        pose_log = np.array(poses, np.float64)
        sense_log = np.array(readings, np.float64)
        move_log = np.array(moves, np.uint8)
        driven_log = np.array(drives, np.uint8)
    sonar_log = sense_log[:, 3].astype(np.int8)
    probe_log = np.array(probes, np.int8).reshape(n_steps, 2) if probe else None

    stats = controller.stats()
    missing = [k for k in ("layer_counts", "learned") if k not in stats]
    if missing:
        raise ValueError(f"controller {backend!r} stats() lacks {missing}; "
                         f"it returned keys {sorted(stats)}")
    return RunResult(
        arena=arena, backend=backend, seed=seed, period_ms=period_ms,
        forward_speed=robot.forward_speed, turn_rate=robot.turn_rate,
        time_s=np.arange(n_steps) * dt, x=pose_log[:, 0], y=pose_log[:, 1],
        heading_rad=pose_log[:, 2], move=move_log, driven=driven_log, d_left=sense_log[:, 0],
        d_front=sense_log[:, 1], d_right=sense_log[:, 2], closest_sonar=sonar_log,
        collisions=world.collisions, min_clearance_m=clearance.minimum, limiter=bool(limiter),
        front_offset_m=sensors.laser.front_offset_m,
        wall_seconds=wall_seconds, timing_s=spent, stats=stats, start_tick=start_tick,
        l4_learning=probe_log)
