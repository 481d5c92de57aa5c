"""The host side of the board link (`hdl.link.protocol`, `sim.backends.board`): byte layouts
written out by hand from docs/protocol.md, CRC check values, errors that name the bad value."""

import zlib
from dataclasses import replace

import pytest

from hdl.link import protocol as P
from model.frame import Move, SensorFrame, Side
from sim.backends.board import BoardController

D_MAX = 2000


def test_request_example_of_the_docs():
    # docs/protocol.md, "Request": seq 5, 10 ticks, sonar 3, follow right, real time,
    # 500 / 1200 / 450 mm
    assert P.pack_request(5, 10, 0x13, 500, 1200, 450) == bytes.fromhex(
        "a5 05 0a 13 f4 01 b0 04 c2 01 d9 da bb 4c")
    # the same frame vetoed: flag bit 6
    assert P.pack_request(5, 10, 0x53, 500, 1200, 450) == bytes.fromhex(
        "a5 05 0a 53 f4 01 b0 04 c2 01 a0 af b0 08")
    assert P.REQUEST_LENGTH == 14 and P.RESPONSE_LENGTH == 36
    assert (P.FLAG_VETOED, P.FLAG_RESERVED) == (0x40, 0x80)


def test_request_bytes():
    f = SensorFrame(d_left=0.4567, d_front=2.5, d_right=0.0005, closest_sonar=11, follow="right")
    req = P.Request.from_frame(f, seq=0x42, n_ticks=10, burst=True, d_max_mm=D_MAX)
    data = req.encode()
    # d_left 457 = 0x01C9, d_front clamped to 2000 = 0x07D0, d_right round(0.5) = 0 (half to even)
    # flags: sonar 11 | follow right 0x10 | burst 0x20 = 0x3B
    body = bytes([0x42, 10, 0x3B, 0xC9, 0x01, 0xD0, 0x07, 0x00, 0x00])
    assert data == bytes([0xA5]) + body + zlib.crc32(body).to_bytes(4, "little")
    assert len(data) == P.REQUEST_LENGTH
    left = P.Request.from_frame(f.__class__(1.0, 1.0, 1.0, 0, "left"), seq=0, n_ticks=255,
                                burst=False, d_max_mm=D_MAX)
    assert left.encode()[2:4] == bytes([255, 0x00])
    # the frame's vetoed: flag bit 6
    vetoed = P.Request.from_frame(replace(f, vetoed=True), seq=0x42, n_ticks=10, burst=True,
                                  d_max_mm=D_MAX)
    body = bytes([0x42, 10, 0x7B, 0xC9, 0x01, 0xD0, 0x07, 0x00, 0x00])
    assert vetoed.vetoed is True and not req.vetoed
    assert vetoed.encode() == bytes([0xA5]) + body + zlib.crc32(body).to_bytes(4, "little")


def test_request_mm_match_the_golden_encoding():
    from model.controller import GoldenController
    g = GoldenController()
    for d in (0.0, 0.0004999, 0.0015, 1.2345, 1.9996, 2.0, 7.0):
        f = SensorFrame(d, d / 2, d / 3, 3, "left")
        assert list(P.frame_to_mm(f, g.fixed.d_max_mm)) == [int(v) for v in g.encode(f)[:3]]


@pytest.mark.parametrize("kw, word", [
    (dict(seq=256), "seq"), (dict(seq=-1), "seq"), (dict(n_ticks=0), "n_ticks"),
    (dict(n_ticks=256), "n_ticks"), (dict(d_front=2001), "d_front"),
    (dict(closest_sonar=16), "closest_sonar"), (dict(follow="up"), "follow"),
    (dict(burst=1), "burst"), (dict(d_left=1.5), "d_left"), (dict(vetoed=1), "vetoed"),
    (dict(vetoed=None), "vetoed"),
])
def test_request_refuses_bad_values(kw, word):
    args = dict(seq=0, n_ticks=10, d_left=100, d_front=100, d_right=100, closest_sonar=0,
                follow=Side.LEFT, burst=False, vetoed=False, d_max_mm=D_MAX)
    args.update(kw)
    with pytest.raises((ValueError, TypeError), match=word):
        P.Request(**args)


def _response(**over) -> bytearray:
    """A response written out field by field in the order of docs/protocol.md."""
    f = dict(status=0x03 | 0x08 | 0x10, clock=0x01020304, active=[-1] * 5 + list(range(6)),
             l2=[1, 2], l3=[3, 4], l5=[5, 6], complete=[7, 8], td_epochs=0x0102,
             rejected=0xBEEF, dropped=7)
    f.update(over)
    b = bytearray([f["seq"] if "seq" in f else 9, f["status"]])
    b += f["clock"].to_bytes(4, "little")
    b += bytes(a & 0xFF for a in f["active"])
    b += bytes(f["l2"] + f["l3"] + f["l5"] + f["complete"])
    b += f["td_epochs"].to_bytes(2, "little") + f["rejected"].to_bytes(2, "little")
    b += f["dropped"].to_bytes(2, "little")
    return bytearray([0x5A]) + b + zlib.crc32(b).to_bytes(4, "little")


def test_response_decodes_every_field():
    r = P.decode_response(_response(), seq=9)
    assert r.seq == 9 and r.motor == Move.FORWARD | Move.LEFT and r.overrun and r.episode
    assert not r.repeat and P.decode_response(_response(status=0x20)).repeat
    assert r.clock == 0x01020304 and r.active == (-1,) * 5 + tuple(range(6))
    assert [r.fields[k] for k in ("l2_left", "l2_right", "l3_left", "l3_right", "l5_left",
                                  "l5_right", "complete_left", "complete_right")] == list(range(1, 9))
    assert r.fields["td_epochs"] == 0x0102 and r.rejected == 0xBEEF and r.dropped == 7
    assert len(_response()) == P.RESPONSE_LENGTH == 36


@pytest.mark.parametrize("mutate, word", [
    (lambda b: b[:-1], "36 bytes"), (lambda b: bytes([0x5B]) + b[1:], "sync"),
    (lambda b: b[:5] + bytes([b[5] ^ 4]) + b[6:], "CRC"),
])
def test_response_errors(mutate, word):
    with pytest.raises(P.ProtocolError, match=word):
        P.decode_response(mutate(bytes(_response())))


def test_response_wrong_seq_and_reserved_status():
    with pytest.raises(P.ProtocolError, match="seq 9, expected 10"):
        P.decode_response(_response(), seq=10)
    with pytest.raises(P.ProtocolError, match="reserved"):
        P.decode_response(_response(status=0x40))


class FakePort:
    """A serial port whose board answers from a list of canned responses (None: silence)."""

    def __init__(self, answers):
        self.answers, self.written, self.pending = list(answers), [], b""

    def write(self, data):
        self.written.append(bytes(data))
        a = self.answers.pop(0)
        self.pending += b"" if a is None else bytes(a)

    @property
    def in_waiting(self):
        return len(self.pending)

    def read(self, n):
        out, self.pending = self.pending[:n], self.pending[n:]
        return out


C0 = 0x01020304                     # the board's clock at the first response


def test_backend_retries_then_reports():
    frame = SensorFrame(0.5, 1.0, 1.5, 4, "left")
    port = FakePort([None, _response(seq=0), _response(seq=1, status=0x04, clock=C0 + 10)])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    assert ctrl.run(frame, 10) == Move.FORWARD | Move.LEFT       # after one retry
    assert port.written[0] == port.written[1] and ctrl.retried == 1
    assert ctrl.run(frame, 10) == Move.RIGHT
    assert port.written[2][1] == 1                                # next sequence number
    s = ctrl.stats()
    assert s["layer_counts"]["l4_right"] == {"connected": 4, "fired": 6, "completed": 8}
    assert s["board"]["rejected"] == 0xBEEF and s["learned_carried"] is False
    with pytest.raises(RuntimeError, match="seq 2 after 2 attempts"):
        _no_answer(frame)


def _no_answer(frame):
    ctrl = BoardController(FakePort([None, None]), retries=1, timeout_s=0.01)
    ctrl.seq = 2
    ctrl.run(frame, 5)


def test_backend_splits_long_runs():
    port = FakePort([_response(seq=0), _response(seq=1, clock=C0 + 45)])
    BoardController(port, burst=True, timeout_s=0.01).run(SensorFrame(1, 1, 1, 0, "left"), 300)
    assert [w[2] for w in port.written] == [255, 45]


def test_backend_sends_vetoed_with_the_frame_first_tick():
    # vetoed concerns the frame's first tick: in the request's flags (bit 6), of the first
    # request only when the frame is split; a retry sends the same bytes; a frame that is not
    # vetoed clears it
    vetoed = SensorFrame(1, 1, 1, 0, "left", vetoed=True)
    port = FakePort([_response(seq=0), _response(seq=1, clock=C0 + 45), None,
                     _response(seq=2, clock=C0 + 55), _response(seq=3, clock=C0 + 65)])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    ctrl.run(vetoed, 300)
    ctrl.run(vetoed, 10)
    ctrl.run(replace(vetoed, vetoed=False), 10)
    assert [(w[1], w[2], w[3]) for w in port.written] == [
        (0, 255, 0x60), (1, 45, 0x20), (2, 10, 0x60), (2, 10, 0x60), (3, 10, 0x20)]
    for w in port.written:
        assert zlib.crc32(w[1:10]).to_bytes(4, "little") == w[10:]


def test_backend_takes_a_repeat_without_double_counting():
    # the response to seq 1 is lost; the retry of seq 1 gets the stored response (repeat bit):
    # the clock advanced once, by the 10 ticks asked for
    frame = SensorFrame(0.5, 1.0, 1.5, 4, "left")
    port = FakePort([_response(seq=0), None, _response(seq=1, status=0x20, clock=C0 + 10)])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    ctrl.run(frame, 10)
    ctrl.run(frame, 10)
    assert ctrl.retried == 1 and ctrl.clock == C0 + 10 and ctrl.seq == 2


def test_backend_reports_a_desynchronised_board():
    frame = SensorFrame(0.5, 1.0, 1.5, 4, "left")
    port = FakePort([_response(seq=0), _response(seq=1, clock=C0 + 20)])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    ctrl.run(frame, 10)
    with pytest.raises(RuntimeError, match="advanced by 20 ticks .* of 10 ticks"):
        ctrl.run(frame, 10)


def test_backend_skips_a_stale_first_repeat():
    # the board's last accepted seq is 0 from an earlier run: its answer to this host's first
    # request is a repeat, so the host moves on to seq 1
    port = FakePort([_response(seq=0, status=0x20), _response(seq=1)])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    ctrl.run(SensorFrame(1, 1, 1, 0, "left"), 10)
    assert [w[1] for w in port.written] == [0, 1] and ctrl.clock == C0 and ctrl.seq == 2


def test_backend_hunts_the_sync_byte_and_discards_stale_responses():
    junk = bytes([0x00, 0x5A, 0x13, 0xFF])        # a false sync byte among them
    port = FakePort([junk + bytes(_response(seq=7)) + bytes(_response(seq=0))])
    ctrl = BoardController(port, burst=True, timeout_s=0.01)
    ctrl.run(SensorFrame(1, 1, 1, 0, "left"), 10)
    assert ctrl.stale == 1 and ctrl.discarded == len(junk) and ctrl.last.seq == 0


def test_backend_refuses_a_port_it_cannot_bound():
    class Blocking:
        def read(self, n):
            return b""

        def write(self, data):
            pass
    with pytest.raises(TypeError, match="in_waiting or timeout"):
        BoardController(Blocking())
    with pytest.raises(ValueError, match="timeout_s"):
        BoardController(FakePort([]), timeout_s=float("inf"))
