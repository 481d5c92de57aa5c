"""Every place where our defaults depart from a value the paper states, in one table.

A row names the departure, gives the paper's value and where it is stated, ours, and the
overrides that restore the paper's value: ``section.field=value`` assignments of
`model.params.ControllerParams` (as ``--set`` takes them) or the safety limiter. The paper's
version (``PROTOCOL=paper``) is the defaults with every row restored; an ablation restores one
row at a time. What the paper leaves open (the speeds, the laser regions, the ideal sonar off
the target distance, the "small difference", the activity measure's time constant...) is not a
row: it stays at our choice in both.

A `Setting` is what one evaluation runs: the controller's parameters, the simulator's front
region offset and limiter, and the sensor-noise scale.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace

from model.params import DEFAULT, ControllerParams, paper_protocol
from sim.world import pioneer
from sim.world.laser import FRONT_OF_BODY_M, FRONT_OFFSET_M, Laser
from sim.world.robot import FORWARD_SPEED_M_S
from sim.world.sensors import Sensors
from sim.world.sonar import SONAR_NOISE_M, SonarRing

__all__ = ["Departure", "DEPARTURES", "Setting", "PROTOCOLS", "override", "departure",
           "setting_for", "restore", "protocol", "noisy_sensors"]


@dataclass(frozen=True)
class Departure:
    """One departure of the defaults from a value the paper states.

    ``sets``: assignments to the controller's parameters (`override`); ``limiter``: the
    simulator's safety limiter; ``front_offset_m``: the front laser region's offset (m); each
    None or empty where the row does not touch it.
    A row with no override at all names a departure that needs a change of the model to
    restore (listed, not ablated)."""
    name: str
    paper: str
    section: str
    ours: str
    sets: tuple[str, ...] = ()
    limiter: bool | None = None
    front_offset_m: float | None = None

    @property
    def restorable(self) -> bool:
        return bool(self.sets) or self.limiter is not None or self.front_offset_m is not None

    def overrides(self) -> str:
        """The overrides as command-line words (for the table), or "-"."""
        words = [f"--set {s}" for s in self.sets]
        if self.limiter is False:
            words.append("LIMITER=0")
        if self.front_offset_m is not None:
            words.append(f"FRONT_OFFSET={self.front_offset_m:.3f}")
        return " ".join(words) or "-"


_L3 = DEFAULT.synapse("layer3")

DEPARTURES: tuple[Departure, ...] = (
    Departure("front_offset", "dfront from the front of the robot: 0.9 m is 'an acceptable "
              "distance from the front of the robot'", "III-A",
              f"from {FRONT_OFFSET_M - FRONT_OF_BODY_M:.3f} m ahead of the body's front "
              f"({FRONT_OFFSET_M:g} m ahead of the laser)",
              front_offset_m=FRONT_OF_BODY_M),
    Departure("epoch", "r(S) every second; a movement lasts 3 s", "III-F, (14)",
              f"{DEFAULT.learning.epoch_ms / 1000:g}-s epochs, "
              f"{3 * DEFAULT.learning.epoch_ms / 1000:g}-s movements (the robot at "
              f"{FORWARD_SPEED_M_S:g} m/s)",
              sets=("learning.epoch_ms=1000", "learning.turn_epoch_ms=0")),
    Departure("turn_reward", "r = smin / 7 at the end of each second", "(13)",
              "the change since the movement started: (6 + value now - value at start) / 7",
              sets=("learning.turn_from_start=false",)),
    Departure("regime_timing", "the turn regime from the distances when r is computed "
              "(every second)", "III-F", "latched when the learning movement starts",
              sets=("learning.regime_from_start=false", "learning.regime_from_layer1=false")),
    Departure("hysteresis", "the active neuron has the highest spike frequency of its "
              "cluster", "III", "a challenger must exceed the incumbent's counter by 2048",
              sets=("activity.hysteresis=0",)),
    Departure("forward_stop", "a learning movement lasts three epochs, interrupted only after "
              "an epoch in which the active layer-1 neurons changed", "III-F",
              f"a learning forward also ends, scored and cut, when dfront falls to "
              f"{DEFAULT.learning.forward_stop_m:g} m (the latched forward cleared)",
              sets=("learning.forward_stop_m=0.0",)),
    Departure("movement_order", "the three movements of a layer-4 neuron 'selected in a random "
              "order'", "V", "forward, then the turn away from the neuron's side, then the "
              "turn toward it", sets=("learning.away_first=false",)),
    Departure("start_hold", "a learning movement starts at a layer-4 neuron's output spike: "
              "'the network then begins to learn ... when the same layer 4 neuron outputs "
              "subsequent spikes'", "III-E",
              f"it starts or resumes only once its neuron has been its cluster's active neuron "
              f"for {DEFAULT.learning.start_hold_ms / 1000:g} s",
              sets=("learning.start_hold_ms=0",)),
    Departure("relearning", "learning once, for each novel environment", "III-F, V",
              f"a situation out of the target distance for "
              f"{DEFAULT.learning.relearn_after_ms / 1000:g} s is learned again",
              sets=("learning.relearn_after_ms=0",)),
    Departure("limiter", "none: the SNN's command drives the wheels", "IV",
              "a safety limiter vetoes commands that would touch a wall; a vetoed learning "
              "movement ends unscored and cut", limiter=False),
    Departure("decision_gate", "decision -> layer-4 synapses the same as those into layer 3",
              "III-D", f"tau_in 2000 ms, ASE {DEFAULT.synapse('decision_gate').ase_na:g} nA "
              "(a tonic gate)",
              sets=(f"synapse.decision_gate.tau_in_ms={_L3.tau_in_ms!r}",
                    f"synapse.decision_gate.ase_na={_L3.ase_na!r}")),
    Departure("motor_persistence", "a movement continues until the active layer-1 neurons "
              "change", "III-E/F", "latched until the next layer-5 window; the paper's reading, "
              "motor.persist_until_layer1_change, is in the golden and float models only (the "
              "RTLs refuse it), so it is not restored here: docs/learning.md measures it"),
)

PROTOCOLS = ("defaults", "paper")


def departure(name: str) -> Departure:
    """The row called ``name``; an unknown name raises ValueError naming the known ones."""
    for d in DEPARTURES:
        if d.name == name:
            return d
    raise ValueError(f"unknown departure {name!r}; known: {', '.join(d.name for d in DEPARTURES)}")


def override(params: ControllerParams, assignment: str) -> ControllerParams:
    """``params`` with one ``section.field=value`` (or ``synapse.<class>.<field>=value``)
    changed; anything that does not name a field, or a value its class refuses, raises
    ValueError naming it."""
    key, eq, text = assignment.partition("=")
    if not eq or not key:
        raise ValueError(f"expected section.field=value, not {assignment!r}")
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        raise ValueError(f"{key}: the value {text!r} is not JSON (7, 0.5, true, null)") from None
    path = key.split(".")
    if path[0] == "synapse":
        if len(path) != 3:
            raise ValueError(f"expected synapse.<class>.<field>=value, not {assignment!r}")
        try:
            cls = params.synapse(path[1])
        except KeyError as e:
            raise ValueError(e.args[0]) from None
        _check_field(cls, path[2], key)
        return params.with_synapse(path[1], **{path[2]: value})
    sections = {f.name for f in fields(params) if f.name != "synapses"}
    if len(path) != 2 or path[0] not in sections:
        raise ValueError(f"{key!r} does not name a parameter: expected one of "
                         f"{sorted(sections)} and a field, or synapse.<class>.<field>")
    section = getattr(params, path[0])
    _check_field(section, path[1], key)
    return replace(params, **{path[0]: replace(section, **{path[1]: value})})


def _check_field(obj, name: str, key: str) -> None:
    names = [f.name for f in fields(obj)]
    if name not in names:
        raise ValueError(f"{key!r}: {type(obj).__name__} has no field {name!r}; known: {names}")


def noisy_sensors(*, front_offset_m: float = FRONT_OFFSET_M, noise_scale: float = 1.0) -> Sensors:
    """The default laser and sonar ring with ``noise_scale`` times their noise (laser range and
    bearing, sonar range; 0: none) and the front region at ``front_offset_m``. The compiled
    scanner (`sim.world.scan.Scanner`) reads the noise half-widths from these objects."""
    if isinstance(noise_scale, bool) or not isinstance(noise_scale, (int, float)) \
            or not math.isfinite(noise_scale) or noise_scale < 0:
        raise ValueError(f"noise_scale must be a non-negative finite number, not {noise_scale!r}")
    return Sensors(laser=Laser(front_offset_m=front_offset_m,
                               range_noise_m=noise_scale * pioneer.LASER_RANGE_NOISE_M,
                               angle_noise_rad=noise_scale * pioneer.LASER_ANGLE_NOISE_RAD),
                   sonar=SonarRing(noise_m=noise_scale * SONAR_NOISE_M))


@dataclass(frozen=True)
class Setting:
    """What one evaluation runs: the controller's parameters, the front region's offset (m),
    the safety limiter on or off, the sensor-noise scale, and the departures restored (names,
    for the label)."""
    params: ControllerParams = DEFAULT
    front_offset_m: float = FRONT_OFFSET_M
    limiter: bool = True
    noise_scale: float = 1.0
    restored: tuple[str, ...] = ()

    def sensors(self) -> Sensors:
        return noisy_sensors(front_offset_m=self.front_offset_m, noise_scale=self.noise_scale)


def restore(setting: Setting, name: str) -> Setting:
    """``setting`` with the paper's value of the departure ``name`` (ValueError if unknown, or
    if it has no override)."""
    d = departure(name)
    if not d.restorable:
        raise ValueError(f"departure {name!r} cannot be restored by a setting: {d.ours}")
    params = setting.params
    for assignment in d.sets:
        params = override(params, assignment)
    return replace(setting, params=params,
                   limiter=setting.limiter if d.limiter is None else d.limiter,
                   front_offset_m=(setting.front_offset_m if d.front_offset_m is None
                                   else d.front_offset_m),
                   restored=setting.restored + ((name,) if name not in setting.restored else ()))


def protocol(name: str, base: Setting | None = None) -> Setting:
    """``base`` (the defaults if None) under the protocol ``name``: "defaults" as it is,
    "paper" with every restorable departure restored. Unknown names raise ValueError."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; known: {', '.join(PROTOCOLS)}")
    setting = base if base is not None else Setting()
    if name == "paper":
        for d in DEPARTURES:
            if d.restorable:
                setting = restore(setting, d.name)
    return setting


def setting_for(protocol_name: str = "defaults", *, paper: bool = False,
                restored=()) -> Setting:
    """The defaults, or `model.params.paper_protocol` with ``paper``, under the protocol
    ``protocol_name`` with the departures ``restored`` restored (ValueError naming an unknown
    protocol or departure)."""
    setting = protocol(protocol_name, Setting(params=paper_protocol() if paper else DEFAULT))
    for name in restored:
        setting = restore(setting, name)
    return setting


def markdown_table() -> str:
    """The departures as a markdown table (name, paper, section, ours, overrides)."""
    lines = ["| departure | paper | where | ours | restored by |", "|---|---|---|---|---|"]
    for d in DEPARTURES:
        lines.append(f"| {d.name} | {d.paper} | {d.section} | {d.ours} | `{d.overrides()}` |"
                     if d.restorable else
                     f"| {d.name} | {d.paper} | {d.section} | {d.ours} | - |")
    return "\n".join(lines)
