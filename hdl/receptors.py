"""The five receptors (Figs. 2, 4, 6, 11): phase accumulators, bit-exact
`model.golden.receptors.periods` + `model.blocks.receptors.advance` (golden constants, so
phase_eps = 0: an exact integer compare) with `model.blocks.receptors.orientation`."""

from __future__ import annotations

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.blocks.receptors import orientation
from model.fixed import FixedParams
from model.frame import N_SONARS

from .consts import bits_for, check_fixed, rom

__all__ = ["ReceptorBank"]

N_RECEPTORS = len(T.RECEPTORS)   # front, left, right, orient, decision (model.topology order)


class ReceptorBank(wiring.Component):
    """Five phase-accumulator receptors, advanced once per ``tick``.

    Time is counted in 1/phase_step ms phase units; the ISI of (15) for a distance of d mm is
    phase_at_zero + phase_per_mm d units (8000 + d by default), the orientation ISI of (8) is
    orient_phase[orientation(sonar, follow)] and the decision ISI (Fig. 11) decision_phase[follow].
    On a tick each receptor adds phase_step; when the phase reaches its period it spikes and
    subtracts the period, and if the remainder still reaches the period (the period shrank a lot)
    the phase restarts from 0 (`model.blocks.receptors.advance`).

    The periods are formed from the frame inputs of the tick cycle itself (the golden kernel
    computes them from the frame handed to that tick). Distances above d_max_mm are clamped to
    d_max_mm, as `GoldenController.encode` does before the golden model (whose precondition is
    d <= d_max_mm); ``closest_sonar`` must be < 16.

    Timing: ``tick`` in cycle t; ``spikes`` and ``phase`` hold that tick's result from cycle
    t + 1 (``spikes_valid`` pulses in t + 1) until the next tick. Reset: all phases 0, as in the
    golden model's initial state.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`: phase_step, phase_at_zero, phase_per_mm, d_max_mm,
        orient_phase, decision_phase.

    Members
    -------
    tick : In(1)
        Advance all receptors by one tick (1 ms) this cycle.
    d_left, d_front, d_right : In(bits_for(d_max_mm))
        Laser-region minima in whole mm (0..d_max_mm = 2000).
    closest_sonar : In(4)
        Index 0-15 of the sonar with the shortest reading (Fig. 17).
    follow : In(1)
        Wall-follow side: 0 left, 1 right.
    spikes_valid : Out(1)
        One-cycle pulse: ``spikes`` and ``phase`` are new.
    spikes : Out(5)
        Spike of each receptor on the last tick, bit r = `model.topology.RECEPTORS`[r]
        (front, left, right, orient, decision).
    phase : Out(ArrayLayout(phase_bits, 5))
        The phase accumulators after the last tick (observability; unused logic is removed).
    """

    def __init__(self, *, fixed: FixedParams):
        check_fixed(fixed)
        fx = fixed
        for name in ("phase_step", "phase_at_zero", "phase_per_mm", "d_max_mm"):
            v = getattr(fx, name)
            if not (isinstance(v, int) and v >= 0):
                raise ValueError(f"ReceptorBank: fixed.{name} must be a non-negative int, not {v!r}")
        if fx.phase_step < 1:
            raise ValueError(f"ReceptorBank: phase_step must be positive, not {fx.phase_step!r}")
        self._fixed = fixed
        # indexed by Cat(closest_sonar, follow); codes past the last sonar read 0 (unused)
        self._orient_period = tuple(
            int(fx.orient_phase[orientation(s, f)]) if s < N_SONARS else 0
            for f in (0, 1) for s in range(1 << bits_for(N_SONARS - 1)))
        self._decision_period = tuple(int(v) for v in fx.decision_phase)
        if len(self._decision_period) != 2:
            raise ValueError("ReceptorBank: decision_phase needs one period per follow side")
        self._max_period = max(fx.phase_at_zero + fx.phase_per_mm * fx.d_max_mm,
                               *self._orient_period, *self._decision_period)
        if min(fx.phase_at_zero, *(int(v) for v in fx.orient_phase), *self._decision_period) < 1:
            raise ValueError("ReceptorBank: every period must be at least one phase unit")
        super().__init__({
            "tick": In(1),
            "d_left": In(self.distance_bits), "d_front": In(self.distance_bits),
            "d_right": In(self.distance_bits),
            "closest_sonar": In(bits_for(N_SONARS - 1)), "follow": In(1),
            "spikes_valid": Out(1), "spikes": Out(N_RECEPTORS),
            "phase": Out(data.ArrayLayout(self.phase_bits, N_RECEPTORS)),
        })

    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    @property
    def distance_bits(self) -> int:
        return bits_for(self._fixed.d_max_mm)

    @property
    def period_bits(self) -> int:
        return bits_for(self._max_period)

    @property
    def phase_bits(self) -> int:
        """A phase stays below its period; phase + phase_step must still fit."""
        return bits_for(self._max_period - 1 + self._fixed.phase_step)

    def elaborate(self, platform):
        m = Module()
        fx = self._fixed

        def distance_period(d, name):                                          # (15)
            clamped = Mux(d > fx.d_max_mm, fx.d_max_mm, d)
            p = Signal(self.period_bits, name=name)
            m.d.comb += p.eq(fx.phase_at_zero + clamped * fx.phase_per_mm)
            return p

        # periods in model.golden.receptors.periods order: front, left, right, orient, decision
        periods = [
            distance_period(self.d_front, "period_front"),
            distance_period(self.d_left, "period_left"),
            distance_period(self.d_right, "period_right"),
            rom(m, Cat(self.closest_sonar, self.follow), self._orient_period,         # (8)
                name="period_orient", width=self.period_bits),
            rom(m, self.follow, self._decision_period, name="period_decision",        # Fig. 11
                width=self.period_bits),
        ]
        m.d.sync += self.spikes_valid.eq(self.tick)
        for r, period in enumerate(periods):
            ph = Signal(self.phase_bits, name=f"ph_{T.RECEPTORS[r]}")
            rem = Signal(self.phase_bits, name=f"rem_{T.RECEPTORS[r]}")
            m.d.comb += [ph.eq(self.phase[r] + fx.phase_step), rem.eq(ph - period)]
            with m.If(self.tick):
                with m.If(ph >= period):
                    m.d.sync += [self.spikes[r].eq(1),
                                 self.phase[r].eq(Mux(rem >= period, 0, rem))]
                with m.Else():
                    m.d.sync += [self.spikes[r].eq(0), self.phase[r].eq(ph)]
        return m
