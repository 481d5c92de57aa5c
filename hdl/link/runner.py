"""Tick runner: between the request parser and the controller, runs each accepted frame's ticks
and starts its response; a repeated request is answered again without running any
(docs/protocol.md)."""

from __future__ import annotations

from amaranth import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from . import protocol as P
from .parser import COUNTER_BITS

__all__ = ["TickRunner", "FRAME_FIELDS", "HELD_FIELDS", "FIRST_TICK_FIELDS"]

# the frame fields held at the controller's inputs while all of the frame's ticks run
HELD_FIELDS = ("d_left", "d_front", "d_right", "closest_sonar", "follow")
# the frame fields that concern its first tick only (`model.frame.SensorFrame.vetoed`, applied
# by the golden model to the first of the n ticks of a run): at the controller's inputs from
# when the frame is taken until its first tick is done, 0 for the frame's other ticks
FIRST_TICK_FIELDS = ("vetoed",)
# every frame field, in the order of the controller's ports (`hdl.contract.FRAME_PORTS`)
FRAME_FIELDS = HELD_FIELDS + FIRST_TICK_FIELDS


class TickRunner(wiring.Component):
    """Takes one checked frame from `FrameParser` when ready (``accept``), holds it at the
    controller's inputs and requests its ``n_ticks`` ticks: in real-time mode one at each
    ``ms_strobe`` (a strobe while the controller is still busy is requested anyway: the
    controller sets its sticky ``overrun``), in burst mode each as soon as the previous one is
    done. After the last tick it starts the response with the link's counters as they are then
    (latched, so the response can be sent again unchanged) and becomes ready when the response
    has been sent.

    ``vetoed`` (`FIRST_TICK_FIELDS`) concerns the frame's first tick only: it is at the
    controller's input from when the frame is taken until the controller is idle after the
    frame's first tick request (the controllers sample the frame in the request cycle; holding
    it through the tick keeps it steady for any that read it later), and 0 at every later tick
    request of the frame, the one in the cycle the first tick ends included.

    A frame whose ``seq`` equals the last accepted frame's is a repeat (the host did not get the
    response): no tick runs, the frame is not taken, and the response is sent again from the
    unchanged controller state and the latched counters, with ``repeat`` set; its ``vetoed``
    reaches no tick.

    Parameters
    ----------
    dist_bits : int
        Width of the distance fields.

    Members
    -------
    frame_valid, seq, n_ticks, burst : In(1), In(8), In(8), In(1)
    d_left, d_front, d_right, closest_sonar, follow, vetoed : In(dist_bits) x 3, In(4), In(1),
            In(1)
        From `FrameParser`.
    accept : Out(1)
        To `FrameParser`: high only while no tick is requested or running and no response is
        being sent.
    rejected, dropped : In(COUNTER_BITS)
        The parser's counters.
    ms_strobe : In(1)
        The millisecond timer.
    tick : Out(1)
        To the controller: request one tick.
    running : Out(1)
        A frame's ticks are being requested or the last of them runs (no tick runs otherwise).
    busy : In(1)
        From the controller: a tick is running.
    hold_d_left, ..., hold_follow : Out(...)
        The frame at the controller's inputs (`HELD_FIELDS`), loaded when a frame is taken.
    hold_vetoed : Out(1)
        The frame's ``vetoed`` until its first tick is requested and while that tick runs, 0
        otherwise (combinational from ``busy``).
    resp_start, resp_seq, resp_repeat : Out(1), Out(8), Out(1)
        To `Responder` (``start``, ``seq``, ``repeat``).
    resp_rejected, resp_dropped : Out(COUNTER_BITS)
        The counters for the response, latched when a new response starts.
    resp_busy : In(1)
        From `Responder`.
    """

    def __init__(self, *, dist_bits: int):
        if isinstance(dist_bits, bool) or not isinstance(dist_bits, int) or dist_bits < 1:
            raise ValueError(f"dist_bits must be a positive integer, not {dist_bits!r}")
        self._dist_bits = dist_bits
        widths = {"d_left": dist_bits, "d_front": dist_bits, "d_right": dist_bits,
                  "closest_sonar": P.FLAG_SONAR_BITS, "follow": 1, "vetoed": 1}
        assert tuple(widths) == FRAME_FIELDS
        # the first-tick state (not ports: the proof, hdl.link.formal, reads them): the taken
        # frame's first tick is still to be requested; it was requested and the controller has
        # not been idle since
        self._first = Signal(name="first")
        self._first_busy = Signal(name="first_busy")
        super().__init__({
            "frame_valid": In(1), "seq": In(8), "n_ticks": In(8), "burst": In(1),
            **{name: In(w) for name, w in widths.items()},
            "accept": Out(1), "rejected": In(COUNTER_BITS), "dropped": In(COUNTER_BITS),
            "ms_strobe": In(1), "tick": Out(1), "running": Out(1), "busy": In(1),
            **{f"hold_{name}": Out(w) for name, w in widths.items()},
            "resp_start": Out(1), "resp_seq": Out(8), "resp_repeat": Out(1),
            "resp_rejected": Out(COUNTER_BITS), "resp_dropped": Out(COUNTER_BITS),
            "resp_busy": In(1),
        })

    @property
    def dist_bits(self) -> int:
        return self._dist_bits

    def _first_tick(self, first, first_busy):
        # when the first-tick fields are at the controller's inputs: until the first tick
        # request and while that tick runs, never in the cycle it ends (a method so that the
        # proof's tests can make a runner that holds them a cycle too long, hdl.link.formal)
        return first | first_busy & self.busy

    def elaborate(self, platform):
        m = Module()
        seq = Signal(8)                    # the last accepted frame's
        have_last = Signal()               # a frame was accepted since reset
        repeat = Signal()
        burst = Signal()
        left = Signal(8)                   # ticks still to request
        m.d.comb += [self.resp_seq.eq(seq), self.resp_repeat.eq(repeat)]

        # the first-tick fields: latched with the frame, at the controller's inputs until the
        # controller is idle after the frame's first tick request
        first, first_busy = self._first, self._first_busy
        latched = {name: Signal.like(getattr(self, name), name=f"frame_{name}")
                   for name in FIRST_TICK_FIELDS}
        m.d.comb += [getattr(self, f"hold_{name}").eq(
                         Mux(self._first_tick(first, first_busy), latched[name], 0))
                     for name in FIRST_TICK_FIELDS]
        with m.If(self.tick & first):
            m.d.sync += first_busy.eq(1)
        with m.Elif(~self.busy):
            m.d.sync += first_busy.eq(0)
        m.d.sync += first.eq(0)            # kept only in RUN, until the first tick request
        with m.FSM() as fsm:
            m.d.comb += self.running.eq(fsm.ongoing("RUN") | fsm.ongoing("FINISH"))
            with m.State("READY"):
                m.d.comb += self.accept.eq(1)
                with m.If(self.frame_valid):
                    with m.If(have_last & (self.seq == seq)):
                        m.d.sync += repeat.eq(1)
                        m.next = "FINISH"
                    with m.Else():
                        m.d.sync += [getattr(self, f"hold_{name}").eq(getattr(self, name))
                                     for name in HELD_FIELDS]
                        m.d.sync += [latched[name].eq(getattr(self, name))
                                     for name in FIRST_TICK_FIELDS]
                        m.d.sync += [seq.eq(self.seq), have_last.eq(1), repeat.eq(0),
                                     burst.eq(self.burst), left.eq(self.n_ticks), first.eq(1)]
                        m.next = "RUN"
            with m.State("RUN"):
                with m.If(left == 0):
                    m.next = "FINISH"
                with m.Elif(burst & ~self.busy | ~burst & self.ms_strobe):
                    m.d.comb += self.tick.eq(1)
                    m.d.sync += left.eq(left - 1)
                with m.Else():
                    m.d.sync += first.eq(first)
            with m.State("FINISH"):            # the last tick runs; then answer
                with m.If(~self.busy):
                    m.d.comb += self.resp_start.eq(1)
                    with m.If(~repeat):
                        m.d.sync += [self.resp_rejected.eq(self.rejected),
                                     self.resp_dropped.eq(self.dropped)]
                    m.next = "ANSWER"
            with m.State("ANSWER"):
                with m.If(~self.resp_busy):
                    m.next = "READY"
        return m
