"""Every constant of the controller, with its unit and the paper's equation or section.

Float values live here and only here. The fixed-point constants of the golden model (and so of
the hardware) are derived from these in `model.fixed`; nothing is typed twice.

Values the paper leaves open (threshold, reset, refractory period, ASE values, tau_in of the
facilitating synapses, time step, activity measure, "small difference", reward regimes) are
marked CHOICE; `docs/model.md` gives the reason for each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from .frame import D_MAX_M

__all__ = [
    "SynapseClass", "NeuronParams", "ReceptorParams", "ActivityParams", "LearningParams",
    "MotorParams", "ControllerParams", "DEFAULT", "SYNAPSE_CLASS_NAMES",
]

DT_MS = 1.0  # CHOICE: one Euler step = one tick = 1 ms of model time


def _positive(owner: str, name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{owner}.{name} must be a positive finite number, not {value!r}")


@dataclass(frozen=True)
class SynapseClass:
    """Tsodyks-Markram kinetics (4)-(6) with facilitation (7), and the efficacy of (3).

    tau_facil_ms None marks a depressing synapse: U1 stays at u_se (no (7))."""
    name: str
    u_se: float                  # utilisation of synaptic efficacy, (4), (5), (7)
    tau_rec_ms: float            # recovery, (4), (6)
    tau_facil_ms: float | None   # facilitation, (7)
    tau_in_ms: float             # inactivation, (5), (6)
    ase_na: float                # absolute synaptic efficacy, (3), nA
    source: str                  # where the numbers come from

    def __post_init__(self):
        owner = f"SynapseClass({self.name!r})"
        if not (isinstance(self.u_se, (int, float)) and 0.0 < self.u_se < 1.0):
            raise ValueError(f"{owner}.u_se must be in (0, 1) (y must stay below 1), "
                             f"not {self.u_se!r}")
        _positive(owner, "tau_rec_ms", self.tau_rec_ms)
        _positive(owner, "tau_in_ms", self.tau_in_ms)
        if self.tau_facil_ms is not None:
            _positive(owner, "tau_facil_ms", self.tau_facil_ms)
        if min(self.tau_rec_ms, self.tau_in_ms) < DT_MS:
            raise ValueError(f"{owner}: time constants below the {DT_MS} ms step make Euler unstable")
        if not (isinstance(self.ase_na, (int, float)) and math.isfinite(self.ase_na)
                and self.ase_na >= 0):
            raise ValueError(f"{owner}.ase_na must be a non-negative number, not {self.ase_na!r}")

    @property
    def facilitating(self) -> bool:
        return self.tau_facil_ms is not None


TAU_IN_FAST_MS = 3.0     # Tsodyks, Pawelzik & Markram 1998 [25]; CHOICE for the facilitating ones
TAU_IN_GATE_MS = 2000.0  # CHOICE: slow (NMDA-like) decision -> layer-4 synapse, a tonic gate

# Order matters: the index of a class is its id in the golden model and the hardware.
_CLASSES = (
    # Layer 1 (Sec. III-A). ASE values: CHOICE, calibrated by model/calibrate.py so that a
    # neuron fires once per input spike exactly over the paper's ISI ranges.
    SynapseClass("front_near", 0.05, 200.0, 915.0, TAU_IN_FAST_MS, 14.220570, "III-A, neuron D"),
    SynapseClass("front_far", 0.05, 804.0, 4000.0, TAU_IN_FAST_MS, 14.177625, "III-A, neuron E"),
    SynapseClass("side_near", 0.05, 200.0, 915.0, TAU_IN_FAST_MS, 14.220570, "III-A, A/F/I"),
    SynapseClass("side_mid", 0.05, 505.0, 1455.0, TAU_IN_FAST_MS, 14.205918, "III-A, B/G/J"),
    SynapseClass("side_far", 0.05, 826.0, 4000.0, TAU_IN_FAST_MS, 14.230820, "III-A, C/H/K"),
    # Decision neurons L and M (Sec. III-D, Fig. 12)
    SynapseClass("decision_left", 0.05, 250.0, 980.0, TAU_IN_FAST_MS, 14.243113, "III-D, neuron L"),
    SynapseClass("decision_right", 0.05, 820.0, 4000.0, TAU_IN_FAST_MS, 14.246171, "III-D, neuron M"),
    # Layers 2-4 (Secs. III-B to III-D)
    SynapseClass("layer2", 0.03, 600.0, 1950.0, TAU_IN_FAST_MS, 18.27, "III-B, Fig. 8"),
    SynapseClass("layer3", 0.05, 250.0, 4000.0, TAU_IN_FAST_MS, 15.83, "III-C, Fig. 10"),
    SynapseClass("layer4", 0.05, 10.0, 2000.0, TAU_IN_FAST_MS, 1.19, "III-D, Fig. 14"),
    SynapseClass("decision_gate", 0.05, 250.0, 4000.0, TAU_IN_GATE_MS, 0.16,
                 "III-D: decision -> layer 4, layer-3 parameters"),
    # Layer 5: depressing, the standard parameters of [25]; ASE is learned from 100 nA
    SynapseClass("layer5", 0.5, 800.0, None, TAU_IN_FAST_MS, 100.0, "III-E/F, [25]"),
)
SYNAPSE_CLASS_NAMES = tuple(c.name for c in _CLASSES)


@dataclass(frozen=True)
class NeuronParams:
    """Leaky integrate-and-fire neuron (1)-(3)."""
    tau_mem_ms: float = 40.0      # (1)
    r_in_mohm: float = 100.0      # (1)
    threshold_mv: float = 15.0    # CHOICE: firing threshold, above rest
    reset_mv: float = 0.0         # CHOICE: reset to rest
    refractory_ms: int = 2        # CHOICE: absolute refractory period

    def __post_init__(self):
        _positive("NeuronParams", "tau_mem_ms", self.tau_mem_ms)
        _positive("NeuronParams", "r_in_mohm", self.r_in_mohm)
        _positive("NeuronParams", "threshold_mv", self.threshold_mv)
        if not 0.0 <= self.reset_mv < self.threshold_mv:
            raise ValueError(f"NeuronParams.reset_mv must be in [0, threshold), not {self.reset_mv!r}")
        if not (isinstance(self.refractory_ms, int) and 0 <= self.refractory_ms <= 255):
            raise ValueError(f"NeuronParams.refractory_ms must be an integer 0-255, "
                             f"not {self.refractory_ms!r}")


@dataclass(frozen=True)
class ReceptorParams:
    """Receptors: distance (15), orientation (8), decision (Fig. 11). ISIs in ms. The distances
    they see are clamped at `model.frame.D_MAX_M` (the frame's bound, not a parameter)."""
    isi_per_m: float = 20.0        # (15): ISI = 20 d + 160
    isi_at_zero_ms: float = 160.0  # (15): the layer-1 side classes near < 0.9 m <= target
                                   # <= 1.1 m < far
    orient_isi_ms: tuple = (160.0, 180.0, 200.0)  # (8): front, wall-follow side, back
    decision_isi_ms: tuple = (160.0, 200.0)       # Fig. 11: follow left, follow right
    # Fixed-point receptors count time in 1/ticks_per_ms_unit ms: the ISI of (15) is then the
    # exact integer (8000 + d_mm) / 50 ms -> 8000 + d_mm units (see model.fixed).
    phase_units_per_ms: int = 50

    def __post_init__(self):
        _positive("ReceptorParams", "isi_per_m", self.isi_per_m)
        _positive("ReceptorParams", "isi_at_zero_ms", self.isi_at_zero_ms)
        for name in ("orient_isi_ms", "decision_isi_ms"):
            for v in getattr(self, name):
                _positive("ReceptorParams", name, v)
        if len(self.orient_isi_ms) != 3 or len(self.decision_isi_ms) != 2:
            raise ValueError("ReceptorParams: orient_isi_ms needs 3 values, decision_isi_ms 2")


@dataclass(frozen=True)
class ActivityParams:
    """CHOICE: "active" = highest output spike frequency in the cluster (Sec. III), measured by
    a leaky spike counter per neuron: a <- a - ceil(a / 2^decay_shift) + increment * spike.
    The active neuron is the cluster's argmax (ties: lowest index) among traces > 0."""
    decay_shift: int = 8      # time constant 2^8 ms = 256 ms, about one and a half ISIs
    increment: int = 4096     # >> 2^decay_shift, so that the decay is exponential
    bits: int = 20            # saturating counter width
    hysteresis: int = 2048    # CHOICE (docs/learning.md): a neuron replaces its cluster's active
                              # one only when its counter exceeds the incumbent's by this or more
                              # (half a spike's increment; 0: plain argmax)

    def __post_init__(self):
        if not (isinstance(self.decay_shift, int) and 1 <= self.decay_shift <= 16):
            raise ValueError(f"ActivityParams.decay_shift must be 1-16, not {self.decay_shift!r}")
        if not (isinstance(self.increment, int) and 1 <= self.increment < 2 ** self.bits):
            raise ValueError(f"ActivityParams.increment must be 1..2^bits-1, not {self.increment!r}")
        if not (isinstance(self.hysteresis, int) and 0 <= self.hysteresis < 2 ** self.bits):
            raise ValueError(f"ActivityParams.hysteresis must be 0..2^bits-1, not {self.hysteresis!r}")


@dataclass(frozen=True)
class LearningParams:
    """TD learning of layer 4 -> layer 5 efficacy (9)-(14) and its movement protocol."""
    eta_na: float = 10.0            # (11) learning rate
    gamma: float = 0.99             # (10) discount
    v0: float = 1.98                # (14) V(S0)
    v_coef: tuple = ((5.0, -3.0), (2.0, -1.0), (0.0, 0.0))  # (14): V(St) = a r(St) + b r(St-1)
    ase_init_na: float = 100.0      # Sec. V: all ASE values initialised to 100
    ase_max_na: float = 255.0       # saturation of the stored efficacy
    epoch_ms: int = 4000            # CHOICE: r(S) every epoch; Sec. III-F's 1 s, four times as
                                    # long to match the robot's slow speed (sim.world.robot;
                                    # docs/learning.md)
    epochs: int = 3                 # a movement lasts 3 epochs (Sec. III-F: 3 s)
    front_far_m: float = 0.9        # (12): full reward when dfront >= 0.9 m
    forward_offset: float = 0.1     # (12): r = 0.1 + dfront
    turn_near_m: float = 0.9        # closer than this -> ideal is facing away (Sec. III-F)
    turn_far_m: float = 1.1         # farther than this -> ideal is facing toward (both at the
                                    # layer-1 side classes' boundaries, isi_at_zero_ms)
    # CHOICE (docs/learning.md, "The ideal sonar"): (13)'s ideal closest sonar, counted from the
    # follow-side pair: too far, facing the wall, this many sonars toward the front; too close,
    # facing away, this many toward the back. Two, so that a neuron facing away (K) by one
    # sonar with a wall ahead learns to turn further away, as the table of wanted movements has
    turn_ideal_toward: int = 1
    turn_ideal_away: int = 2
    turn_small_difference_na: float = 1.5  # CHOICE: |ASE_left - ASE_right| below -> cut both
    # CHOICE (docs/learning.md): protocol variants that start each movement from its own
    # neuron's situation and relearn a situation that keeps the robot out of the band;
    # `paper_protocol` turns them all off (Sec. III-F as written). Each one's effect on the
    # defaults: docs/model.md, "Departures from the paper".
    interrupt_on_winner_change: bool = False  # an epoch in which the layer-4 winner of the
                                              # episode's cluster changed interrupts it
    start_hold_ms: int = 1000       # an episode starts/resumes only once the layer-4 winner has
                                    # held this long (a saturating counter per cluster): without
                                    # it most learning movements start on a winner that holds
                                    # for a fraction of a second, and are scored in another
                                    # neuron's situation (docs/learning.md, "A learning movement
                                    # starts on a settled winner")
    turn_epoch_ms: int = 0          # epoch of the turn movements; 0: epoch_ms
    regime_from_start: bool = True  # turn reward regime (13) latched when the episode starts
    regime_from_layer1: bool = False  # turn reward regime (13) read from the active layer-1
                                      # front and follow-side neurons (D or A/F: too close,
                                      # C/H: too far), the distances only while none is active
    turn_from_start: bool = True    # (13) scores the change since the movement (re)started:
                                    # 6 + value now - value at the start, clamped to 0..7, so a
                                    # turn is not scored from where the movement before it
                                    # left the robot
    relearn_after_ms: int = 40000   # after this long out of the target distance (turn regime
                                    # not 0) with no episode running, the completed follow-side
                                    # layer-4 winner is learned again; 0: never
    relearn_progress_m: float = 0.0  # the time out of the target distance counts again from
                                    # zero whenever the distance (min(d_side, d_front), as the
                                    # regime reads it) comes this much nearer the target range
                                    # than it has been since the count started, so a winner
                                    # bringing the robot back is not learned again; 0: off
                                    # (docs/learning.md, "What to try next"; the RTLs refuse it)
    away_first: bool = True         # each layer-4 neuron learns forward, then the turn away
                                    # from its cluster's side, then the turn toward it, the
                                    # order with the best worst runs (docs/learning.md, "The
                                    # order of the three movements"); False: Sec. V's random
                                    # order, drawn per neuron from the seed
                                    # (model.blocks.selforg.movement_orders)
    forward_stop_m: float = 0.7     # CHOICE (docs/learning.md): a learning forward whose dfront
                                    # falls to this ends there: its epoch is scored (12) at
                                    # once, the movement is finished and cut (kept on, it would
                                    # run into the wall ahead) and the latched movement
                                    # cleared, so the robot stops with room to turn in place;
                                    # 0: off (Sec. III-F)

    def __post_init__(self):
        for name in ("eta_na", "v0", "ase_init_na", "ase_max_na", "front_far_m",
                     "turn_near_m", "turn_far_m"):
            _positive("LearningParams", name, getattr(self, name))
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"LearningParams.gamma must be in (0, 1], not {self.gamma!r}")
        if not self.turn_near_m <= self.turn_far_m:
            raise ValueError("LearningParams.turn_near_m must not exceed turn_far_m")
        if self.epochs != len(self.v_coef):
            raise ValueError(f"LearningParams.v_coef needs one pair per epoch ({self.epochs})")
        for name in ("turn_ideal_toward", "turn_ideal_away"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 7):
                raise ValueError(f"LearningParams.{name} must be a sonar count 0-7, not {v!r}")
        if not self.ase_init_na < self.ase_max_na:
            raise ValueError("LearningParams.ase_init_na must be below ase_max_na")
        if self.turn_small_difference_na < 0:
            raise ValueError("LearningParams.turn_small_difference_na must not be negative")
        stop = self.forward_stop_m
        if isinstance(stop, bool) or not isinstance(stop, (int, float)) \
                or not 0.0 <= stop <= self.front_far_m:
            raise ValueError(f"LearningParams.forward_stop_m must be 0 (off) to front_far_m "
                             f"({self.front_far_m} m), not {self.forward_stop_m!r}")
        if not isinstance(self.away_first, bool):
            raise ValueError(f"LearningParams.away_first must be true or false, "
                             f"not {self.away_first!r}")
        progress = self.relearn_progress_m
        if isinstance(progress, bool) or not isinstance(progress, (int, float)) \
                or not 0.0 <= progress <= D_MAX_M:
            raise ValueError(f"LearningParams.relearn_progress_m must be 0 (off) to {D_MAX_M} m, "
                             f"not {progress!r}")
        for name in ("start_hold_ms", "turn_epoch_ms", "relearn_after_ms"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 65535:
                raise ValueError(f"LearningParams.{name} must be an integer 0-65535 ms, not {v!r}")


@dataclass(frozen=True)
class MotorParams:
    """CHOICE: the layer-5 spikes that follow one layer-4 spike are gathered for window_ms
    after the first of them and then latched as the movement (the CPG of Sec. III-F keeps it)."""
    window_ms: int = 8
    # Sec. III-F: "that movement continues until the robot senses a change in the environment
    # that will cause a change in the active layer 1 neurons"; off: until the next window
    persist_until_layer1_change: bool = False  # a latched movement holds, and layer-5 spikes
                                               # open no window, until an active layer-1
                                               # neuron differs from those at the latch
    stop_at_layer1_change: bool = False        # with it: the movement ends at that change
                                               # (no movement until the next window)

    def __post_init__(self):
        if not (isinstance(self.window_ms, int) and 1 <= self.window_ms <= 255):
            raise ValueError(f"MotorParams.window_ms must be 1-255, not {self.window_ms!r}")
        for name in ("persist_until_layer1_change", "stop_at_layer1_change"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"MotorParams.{name} must be true or false, "
                                 f"not {getattr(self, name)!r}")
        if self.stop_at_layer1_change and not self.persist_until_layer1_change:
            raise ValueError("MotorParams.stop_at_layer1_change needs "
                             "persist_until_layer1_change")


@dataclass(frozen=True)
class ControllerParams:
    synapses: tuple = _CLASSES
    neuron: NeuronParams = field(default_factory=NeuronParams)
    receptors: ReceptorParams = field(default_factory=ReceptorParams)
    activity: ActivityParams = field(default_factory=ActivityParams)
    learning: LearningParams = field(default_factory=LearningParams)
    motor: MotorParams = field(default_factory=MotorParams)

    def __post_init__(self):
        names = tuple(c.name for c in self.synapses)
        if names != SYNAPSE_CLASS_NAMES:
            raise ValueError(f"ControllerParams.synapses must be the classes {SYNAPSE_CLASS_NAMES}"
                             f" in that order, not {names}")

    def synapse(self, name: str) -> SynapseClass:
        try:
            return self.synapses[SYNAPSE_CLASS_NAMES.index(name)]
        except ValueError:
            raise KeyError(f"unknown synapse class {name!r}; known: {SYNAPSE_CLASS_NAMES}") from None

    def with_synapse(self, name: str, **changes) -> "ControllerParams":
        i = SYNAPSE_CLASS_NAMES.index(name)
        classes = list(self.synapses)
        classes[i] = replace(classes[i], **changes)
        return replace(self, synapses=tuple(classes))


DEFAULT = ControllerParams()


def paper_protocol(p: ControllerParams = DEFAULT) -> ControllerParams:
    """p with every protocol variant off: the learning protocol of Sec. III-F as written, but
    for its epoch, which stays p's (by default 4 s, the paper's 1 s scaled with our robot's
    speed; LearningParams.epoch_ms)."""
    return replace(p, activity=replace(p.activity, hysteresis=0),
                   learning=replace(p.learning, interrupt_on_winner_change=False, start_hold_ms=0,
                                    turn_epoch_ms=0, regime_from_start=False,
                                    regime_from_layer1=False, relearn_after_ms=0,
                                    turn_from_start=False, forward_stop_m=0.0,
                                    away_first=False))
