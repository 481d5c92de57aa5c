"""`sim.backends.board` against boards on a pseudo-terminal, through a real ``serial.Serial``
opened with pyserial's default ``timeout=None`` (a read that would block forever if the backend
did not bound it): a silent board, one that only sends garbage, one that answers late, and one
that puts garbage before its answers. The board here is written from docs/protocol.md: requests
checked with zlib.crc32, a repeated seq answered with the stored response (repeat bit set) and
no tick run."""

import os
import select
import threading
import time
import tty
import zlib

import pytest
import serial

from hdl.link import protocol as P
from model.frame import SensorFrame
from sim.backends.board import BoardController, BoardTimeout

FRAME = SensorFrame(0.5, 1.0, 1.5, 4, "left")
TIMEOUT_S = 0.05


def _response(seq: int, clock: int, repeat: bool) -> bytes:
    body = bytes([seq, 0x01 | (0x20 if repeat else 0)]) + clock.to_bytes(4, "little")
    body += bytes(P.RESPONSE_LENGTH - 1 - 4 - len(body))
    return b"\x5a" + body + zlib.crc32(body).to_bytes(4, "little")


class Board(threading.Thread):
    """The board end of a pty. ``delay(k)``: seconds before the answer to the k-th request
    (None: no answer); ``garbage``: bytes sent before each answer; ``spew``: garbage sent all
    the time instead of answers."""

    def __init__(self, *, delay=lambda k: 0.0, garbage=b"", spew=False):
        super().__init__(daemon=True)
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.name = os.ttyname(slave)
        self._slave = slave
        self.delay, self.garbage, self.spew = delay, garbage, spew
        self.clock, self.last_seq, self.stored = 0, None, None
        self.requests = 0
        self.stop = threading.Event()

    def run(self):
        buf, pending = b"", []              # pending: (send time, bytes)
        while not self.stop.is_set():
            r, _, _ = select.select([self.master], [], [], 0.001)
            if r:
                buf += os.read(self.master, 1024)
            while (i := buf.find(P.SYNC_REQUEST)) >= 0 and len(buf) - i >= P.REQUEST_LENGTH:
                frame, buf = buf[i:i + P.REQUEST_LENGTH], buf[i + P.REQUEST_LENGTH:]
                body, crc = frame[1:-4], frame[-4:]
                if zlib.crc32(body).to_bytes(4, "little") != crc:
                    continue
                seq, n_ticks = body[0], body[1]
                if seq == self.last_seq:
                    answer = _response(seq, self.clock, repeat=True)
                else:
                    self.clock += n_ticks
                    self.last_seq = seq
                    answer = _response(seq, self.clock, repeat=False)
                d = self.delay(self.requests)
                self.requests += 1
                if d is not None:
                    pending.append((time.monotonic() + d, self.garbage + answer))
            now = time.monotonic()
            for item in [p for p in pending if p[0] <= now]:
                os.write(self.master, item[1])
                pending.remove(item)
            if self.spew:
                os.write(self.master, bytes([0x5A, 0x01, 0x33]) * 8)

    def close(self):
        self.stop.set()
        self.join(1)
        os.close(self.master)
        os.close(self._slave)


@pytest.fixture
def board_factory():
    boards = []

    def make(**kw):
        b = Board(**kw)
        b.start()
        boards.append(b)
        port = serial.Serial(b.name, baudrate=115200)       # timeout=None: reads block
        assert port.timeout is None
        return b, BoardController(port, burst=True, retries=2, timeout_s=TIMEOUT_S)
    yield make
    for b in boards:
        b.close()


def _bounded(ctrl, limit_s):
    t0 = time.monotonic()
    with pytest.raises(BoardTimeout, match="after 3 attempts"):
        ctrl.run(FRAME, 10)
    return time.monotonic() - t0 < limit_s


def test_silent_board_times_out(board_factory):
    board, ctrl = board_factory(delay=lambda k: None)
    # 3 attempts of deadline_s each, two idle gaps: well under a second
    assert _bounded(ctrl, 3 * ctrl.deadline_s(10) + 0.5)
    assert board.requests == 3


def test_garbage_board_times_out(board_factory):
    board, ctrl = board_factory(delay=lambda k: None, spew=True)
    assert _bounded(ctrl, 3 * (ctrl.deadline_s(10) + TIMEOUT_S) + 0.5)
    assert ctrl.discarded > 0


def test_garbage_before_answers_is_skipped(board_factory):
    board, ctrl = board_factory(garbage=bytes([0x00, 0x5A, 0xFF, 0x5A, 0x10]))
    for _ in range(3):
        ctrl.run(FRAME, 10)
    assert ctrl.clock == board.clock == 30 and ctrl.retried == 0


def test_late_answer_is_not_taken_for_the_next(board_factory):
    # the first answer comes 250 ms late: the retry gets the stored response (repeat), the
    # late one arrives during a later request and is discarded; the board ran every tick once
    board, ctrl = board_factory(delay=lambda k: 0.25 if k == 0 else 0.0)
    for _ in range(3):
        ctrl.run(FRAME, 10)
        time.sleep(0.1)
    ctrl.run(FRAME, 10)
    assert board.clock == ctrl.clock == 40 and ctrl.retried == 1
    assert ctrl.stale + ctrl.discarded >= 1
