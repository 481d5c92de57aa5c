"""The ``board`` backend: the controller on an FPGA board, over its UART (docs/protocol.md).

    make sim BACKEND=board PORT=/dev/ttyUSB1

Each ``run(frame, n_ticks)`` sends one request (`hdl.link.protocol`) and waits for the response;
the board runs the ticks in real time (one per millisecond of its clock) or, with
``burst=True``, back to back. Every read has a deadline set here (the ticks' time, both frames'
time on the wire, ``timeout_s``), whatever port object is given: bytes are taken only as far as
the port says they are waiting (``in_waiting``), or with the port's ``timeout`` set to what is
left of the deadline. The reader hunts for the response sync byte and discards what comes
before it; a response with another seq (a late answer to an earlier attempt) is discarded, and
the input is flushed before every request. A response that does not come in time (the request
or the response was corrupted) is asked for again with the same seq after the line has been
idle for longer than the board's resynchronisation timeout: the board answers a repeated seq
with its stored response and runs no tick. Each response's clock must have advanced by exactly
the ticks asked for since the last one: otherwise the board and the simulation are out of step
and the run stops (`BoardDesync`). After ``retries`` failed attempts the run stops with an
error. The board's controller starts from reset when it is configured: the simulator's seed must
be the one the bitstream was built with (``fpga.build --seed``, default 0), and ``design`` its
controller (`fpga.boards.Board.design`: the default parameters), whose parameters set the
frames' distance clamp. A frame's ``vetoed`` (the last command was not driven) goes into the
flags of its first request only: it concerns the frame's first tick.
"""

from __future__ import annotations

import time
from dataclasses import replace

from hdl.contract import ControllerDesign
from hdl.designs import LaneDesign
from hdl.link import protocol as P
from model.controller import check_run
from model.frame import Move, SensorFrame

__all__ = ["BoardController", "BoardDesync", "BoardTimeout", "ResponseScanner", "DEFAULT_BAUD"]

DEFAULT_BAUD = 115200
RESYNC_S = 0.005          # > the board's 2-ms inter-byte timeout
POLL_S = 0.0005           # sleep between two looks at a port with nothing waiting
CLOCK_MOD = 1 << 32       # the response's clock field wraps


class BoardTimeout(RuntimeError):
    """The board did not answer a request within its deadline, after every retry."""


class BoardDesync(RuntimeError):
    """The board's clock did not advance by the ticks asked for: it ran ticks that the
    simulation did not ask for, or missed some (a reset, another host)."""


class ResponseScanner:
    """The host's reading of the line for the response to one ``seq``: hunts for the sync
    byte, discarding what comes before it; a candidate that does not decode (a false sync byte,
    a corrupted response) loses its first byte and the hunt goes on; a good response to another
    seq (a late one) is discarded whole. ``feed`` returns the response once it is there;
    whatever follows it is discarded."""

    def __init__(self, seq: int):
        self.seq = seq
        self.buf = bytearray()
        self.discarded = 0
        self.stale = 0
        self.errors: list[str] = []

    def feed(self, data: bytes) -> P.Response | None:
        self.buf += data
        buf = self.buf
        while True:
            i = buf.find(P.SYNC_RESPONSE)
            drop = len(buf) if i < 0 else i
            self.discarded += drop
            del buf[:drop]
            if len(buf) < P.RESPONSE_LENGTH:
                return None
            try:
                resp = P.decode_response(buf[:P.RESPONSE_LENGTH])
            except P.ProtocolError as e:
                self.errors.append(str(e))
                self.discarded += 1
                del buf[:1]
                continue
            if resp.seq != self.seq:
                self.stale += 1
                self.errors.append(f"response to seq {resp.seq}, expected {self.seq}: "
                                   "discarded")
                del buf[:P.RESPONSE_LENGTH]
                continue
            self.discarded += len(buf) - P.RESPONSE_LENGTH
            del buf[:]
            return resp


class BoardController:
    """A controller on a board behind a serial port, with the loop's interface
    (``run(frame, n_ticks) -> Move``, ``stats()``, ``backend``).

    ``port`` is a device name (opened with pyserial) or an open port object with ``write``,
    ``read`` and either ``in_waiting`` (e.g. a ``serial.Serial``, whatever its timeout) or a
    settable ``timeout`` that bounds ``read``; ``design`` is the board's controller."""
    backend = "board"

    def __init__(self, port, *, baud: int = DEFAULT_BAUD, burst: bool = False,
                 design: ControllerDesign = LaneDesign(), retries: int = 3,
                 timeout_s: float = 0.1):
        if not isinstance(design, ControllerDesign):
            raise TypeError(f"design must be an hdl.contract.ControllerDesign, not {design!r}")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ValueError(f"retries must be a non-negative integer, not {retries!r}")
        if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) \
                or not 0 < timeout_s < float("inf"):
            raise ValueError(f"timeout_s must be a positive number of seconds, not {timeout_s!r}")
        if isinstance(baud, bool) or not isinstance(baud, int) or baud < 1:
            raise ValueError(f"baud must be a positive integer, not {baud!r}")
        if not isinstance(burst, bool):
            raise TypeError(f"burst must be a bool, not {burst!r}")
        self.d_max_mm = design.fixed.d_max_mm
        if isinstance(port, str):
            import serial
            self.port = serial.Serial(port, baudrate=baud, timeout=0)
        else:
            missing = [a for a in ("read", "write") if not callable(getattr(port, a, None))]
            if missing or not (hasattr(port, "in_waiting") or hasattr(port, "timeout")):
                raise TypeError(f"port must be a device name or a port object with read, "
                                f"write and in_waiting or timeout, not {port!r}")
            self.port = port
        self.baud = getattr(self.port, "baudrate", None) or baud
        self.burst, self.retries, self.timeout_s = burst, retries, timeout_s
        self.seq = 0
        self.clock: int | None = None      # the board's clock after the last response taken
        self.last: P.Response | None = None
        self.retried = 0
        self.stale = 0                     # responses discarded for their seq (late ones)
        self.discarded = 0                 # bytes discarded outside responses

    @classmethod
    def from_env(cls) -> "BoardController":
        """The board on $SNN_BOARD_PORT (``make sim BACKEND=board PORT=...``), at
        $SNN_BOARD_BAUD (default 115200)."""
        import os
        port = os.environ.get("SNN_BOARD_PORT", "")
        if not port:
            raise RuntimeError("backend 'board' needs the serial port: make sim BACKEND=board "
                               "PORT=/dev/ttyUSB1 (or set SNN_BOARD_PORT)")
        baud = os.environ.get("SNN_BOARD_BAUD", str(DEFAULT_BAUD))
        if not baud.isdigit():
            raise ValueError(f"SNN_BOARD_BAUD must be a whole number, not {baud!r}")
        return cls(port, baud=int(baud))

    def run(self, frame: SensorFrame, n_ticks: int) -> Move:
        """Send the frame for ``n_ticks`` ticks (1-255 per request; more are split). The frame's
        ``vetoed`` concerns its first tick: it is sent with the first request only."""
        n_ticks = check_run(frame, n_ticks)
        while n_ticks > 0:
            chunk = min(n_ticks, P.N_TICKS_MAX)
            self.last = self._exchange(frame, chunk)
            n_ticks -= chunk
            frame = replace(frame, vetoed=False)
        return self.last.motor

    def deadline_s(self, n_ticks: int) -> float:
        """How long a response may take after its request was written: both frames on the
        wire (10 bits a byte), the ticks in real time, and ``timeout_s``."""
        wire = (P.REQUEST_LENGTH + P.RESPONSE_LENGTH) * 10 / self.baud
        return self.timeout_s + wire + (0 if self.burst else n_ticks / 1000)

    def _exchange(self, frame: SensorFrame, n_ticks: int) -> P.Response:
        errors = []
        req = P.Request.from_frame(frame, seq=self.seq, n_ticks=n_ticks, burst=self.burst,
                                   d_max_mm=self.d_max_mm)
        resp, attempt = self._attempts(req, errors)
        if resp.repeat and attempt == 0 and self.clock is None:
            # the first answer of this host is a repeat, not to a retry of its own: the
            # board's stored answer to a request of an earlier run with the same seq; nothing
            # ran: the next seq, once
            self.seq = (self.seq + 1) % 256
            req = P.Request.from_frame(frame, seq=self.seq, n_ticks=n_ticks, burst=self.burst,
                                       d_max_mm=self.d_max_mm)
            resp, attempt = self._attempts(req, errors)
            if resp.repeat and attempt == 0:
                raise BoardDesync(f"board answered two different seqs ({(req.seq - 1) % 256}, "
                                  f"{req.seq}) as repeats: it is out of step")
        if self.clock is not None:
            advanced = (resp.clock - self.clock) % CLOCK_MOD
            if advanced != n_ticks:
                raise BoardDesync(
                    f"board clock advanced by {advanced} ticks for request seq {req.seq} of "
                    f"{n_ticks} ticks (clock {self.clock} -> {resp.clock}, "
                    f"{self.retried} retries so far): the board is out of step")
        self.clock = resp.clock
        self.seq = (self.seq + 1) % 256
        return resp

    def _attempts(self, req: P.Request, errors: list) -> tuple[P.Response, int]:
        data = req.encode()
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(RESYNC_S)
                self.retried += 1
            self._flush()
            self.port.write(data)
            resp = self._await(req.seq, time.monotonic() + self.deadline_s(req.n_ticks), errors)
            if resp is not None:
                return resp, attempt
        raise BoardTimeout(f"board did not answer request seq {req.seq} after "
                           f"{self.retries + 1} attempts: {errors}")

    def _flush(self):
        """Drop whatever is waiting (a late response, garbage), for at most ``timeout_s``."""
        if hasattr(self.port, "in_waiting"):
            deadline = time.monotonic() + self.timeout_s
            while (k := self.port.in_waiting) and time.monotonic() < deadline:
                self.discarded += len(self.port.read(k))
        if callable(getattr(self.port, "reset_input_buffer", None)):
            self.port.reset_input_buffer()

    def _read_some(self, n: int, deadline: float) -> bytes | None:
        """Up to ``n`` bytes that are there now (b"" if none yet); None once the deadline has
        passed. Never blocks past the deadline."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        if hasattr(self.port, "in_waiting"):
            k = self.port.in_waiting
            if k:
                return self.port.read(min(k, n))
            time.sleep(min(POLL_S, remaining))
            return b""
        self.port.timeout = remaining
        return self.port.read(n)

    def _await(self, seq: int, deadline: float, errors: list) -> P.Response | None:
        """The response to ``seq``; None at the deadline."""
        scan = ResponseScanner(seq)
        try:
            while True:
                resp = scan.feed(b"")
                if resp is not None:
                    return resp
                chunk = self._read_some(P.RESPONSE_LENGTH - len(scan.buf), deadline)
                if chunk is None:
                    scan.errors.append(f"no response to seq {seq} within its deadline"
                                       + (f" ({len(scan.buf)} bytes of one)" if scan.buf else ""))
                    return None
                scan.buf += chunk
        finally:
            self.discarded += scan.discarded
            self.stale += scan.stale
            errors.extend(scan.errors)

    def stats(self) -> dict:
        """The last response's telemetry in the shape of `model.controller.Controller.stats`
        where the protocol carries it. The per-neuron learned ASE is not carried by the
        protocol: ``learned`` is an empty list and ``learned_carried`` False."""
        if self.last is None:
            raise RuntimeError("no response from the board yet: run() first")
        f = self.last.fields
        counts = {k: f[k] for k in ("l2_left", "l2_right", "l3_left", "l3_right")}
        for side in ("left", "right"):
            counts[f"l4_{side}"] = {"connected": f[f"l3_{side}"], "fired": f[f"l5_{side}"],
                                    "completed": f[f"complete_{side}"]}
        return {"layer_counts": counts, "learned": [], "learned_carried": False,
                "board": {"clock": f["clock"], "td_epochs": f["td_epochs"],
                          "overrun": self.last.overrun, "rejected": f["rejected"],
                          "dropped": f["dropped"], "retried": self.retried,
                          "stale": self.stale, "discarded_bytes": self.discarded,
                          "active": list(self.last.active)}}
