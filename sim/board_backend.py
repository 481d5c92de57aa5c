"""The ``board`` backend: the controller on an FPGA board, over its UART (docs/protocol.md).

    make sim BACKEND=board PORT=/dev/ttyUSB1

Each ``run(frame, n_ticks)`` sends one request (`hdl.link.protocol`) and waits for the response;
the board runs the ticks in real time (one per millisecond of its clock) or, with
``burst=True``, back to back. A response that does not come (the request was corrupted on the
line and rejected) or does not decode is retried after the line has been idle for longer than
the board's resynchronisation timeout; after ``retries`` failures the run stops with an error.
The board's controller starts from reset when it is configured: the simulator's seed must be
the one the bitstream was built with (``fpga.build --seed``, default 0).
"""

from __future__ import annotations

import time

from hdl.link import protocol as P
from model.controller import check_run
from model.frame import Move, SensorFrame

__all__ = ["BoardController", "DEFAULT_BAUD"]

DEFAULT_BAUD = 115200
RESYNC_S = 0.005          # > the board's 2-ms inter-byte timeout


class BoardController:
    """A controller on a board behind a serial port, with the loop's interface
    (``run(frame, n_ticks) -> Move``, ``stats()``, ``backend``).

    ``port`` is a device name (opened with pyserial) or an object with ``write``, ``read`` and
    ``reset_input_buffer`` (e.g. an open ``serial.Serial``)."""
    backend = "board"

    def __init__(self, port, *, baud: int = DEFAULT_BAUD, burst: bool = False,
                 d_max_mm: int | None = None, retries: int = 3, timeout_s: float = 0.1):
        from model.fixed import derive
        from model.params import DEFAULT
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ValueError(f"retries must be a non-negative integer, not {retries!r}")
        if not isinstance(timeout_s, (int, float)) or not timeout_s > 0:
            raise ValueError(f"timeout_s must be a positive number of seconds, not {timeout_s!r}")
        if not isinstance(burst, bool):
            raise TypeError(f"burst must be a bool, not {burst!r}")
        self.d_max_mm = derive(DEFAULT).d_max_mm if d_max_mm is None else d_max_mm
        if isinstance(port, str):
            import serial
            self.port = serial.Serial(port, baudrate=baud, timeout=timeout_s)
        else:
            self.port = port
        self.burst, self.retries, self.timeout_s = burst, retries, timeout_s
        self.seq = 0
        self.last: P.Response | None = None
        self.retried = 0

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
        """Send the frame for ``n_ticks`` ticks (1-255 per request; more are split)."""
        n_ticks = check_run(frame, n_ticks)
        while n_ticks > 0:
            chunk = min(n_ticks, P.N_TICKS_MAX)
            self.last = self._exchange(frame, chunk)
            n_ticks -= chunk
        return self.last.motor

    def _exchange(self, frame: SensorFrame, n_ticks: int) -> P.Response:
        req = P.Request.from_frame(frame, seq=self.seq, n_ticks=n_ticks, burst=self.burst,
                                   d_max_mm=self.d_max_mm)
        data = req.encode()
        # the board answers after the ticks: n_ticks ms in real time, plus both transfers
        wait_s = self.timeout_s + (0 if self.burst else n_ticks / 1000)
        errors = []
        for attempt in range(self.retries + 1):
            if attempt:
                time.sleep(RESYNC_S)
                self.port.reset_input_buffer()
                self.retried += 1
            self.port.write(data)
            got = self._read(P.RESPONSE_LENGTH, wait_s)
            try:
                resp = P.decode_response(got, seq=req.seq)
            except P.ProtocolError as e:
                errors.append(str(e))
                continue
            self.seq = (self.seq + 1) % 256
            return resp
        raise RuntimeError(f"board did not answer request seq {req.seq} after "
                           f"{self.retries + 1} attempts: {errors}")

    def _read(self, n: int, wait_s: float) -> bytes:
        deadline = time.monotonic() + wait_s
        out = b""
        while len(out) < n and time.monotonic() < deadline:
            out += self.port.read(n - len(out))
        return out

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
                          "active": list(self.last.active)}}
