"""The reference of the board's parser and responder (`hdl.link.reference`) against frames
written out by hand from docs/protocol.md, and the host's reader against corrupted responses
(`sim.verification.fuzz_link`; the full 100 000 of each in make fuzz-link)."""

import zlib
from dataclasses import replace

from hdl.link import protocol as P
from hdl.link.reference import ERROR, GAP, Frame, ReferenceBoard, ReferenceParser, response_bytes
from sim.verification import fuzz_link as fuzz

# docs/protocol.md, "Request": seq 5, 10 ticks, flags 0x13, 500 / 1200 / 450 mm
DOC_REQUEST = bytes.fromhex("a5 05 0a 13 f4 01 b0 04 c2 01 d9 da bb 4c")
DOC_FRAME = Frame(seq=5, n_ticks=10, d_left=500, d_front=1200, d_right=450, closest_sonar=3,
                  follow=1, burst=0, vetoed=0)
# the same frame vetoed (flags 0x53)
DOC_VETOED = bytes.fromhex("a5 05 0a 53 f4 01 b0 04 c2 01 a0 af b0 08")


def _feed(parser, data):
    return [f for f in (parser.feed(e) for e in data) if f is not None]


def test_reference_parser_on_the_documented_frame():
    p = ReferenceParser(2000)
    assert _feed(p, DOC_REQUEST) == [DOC_FRAME] and (p.rejected, p.dropped) == (0, 0)
    bad = bytearray(DOC_REQUEST)
    bad[2] ^= 0x40                                     # n_ticks 0x4A: the CRC no longer matches
    assert _feed(p, bad) == [] and p.rejected == 1
    assert _feed(p, b"\x00\x5a\x11") == [] and p.dropped == 3
    assert _feed(p, list(DOC_REQUEST[:6]) + [ERROR]) == [] and p.rejected == 2
    assert _feed(p, list(DOC_REQUEST[:6]) + [GAP]) == [] and p.rejected == 3
    assert _feed(p, DOC_REQUEST) == [DOC_FRAME]
    assert p.feed(GAP) is None and p.dropped == 3      # a gap while hunting: nothing


def test_reference_parser_refuses_bad_fields_under_a_good_crc():
    p = ReferenceParser(2000)
    body = bytes.fromhex("05 00 13 f4 01 b0 04 c2 01")       # n_ticks 0
    flags = bytes.fromhex("05 0a 93 f4 01 b0 04 c2 01")      # flag bit 7
    far = bytes.fromhex("05 0a 13 f4 01 d1 07 c2 01")        # d_front 2001
    for b in (body, flags, far):
        assert _feed(p, b"\xa5" + b + zlib.crc32(b).to_bytes(4, "little")) == []
    assert p.rejected == 3
    assert _feed(p, b"\xa5" + far[:5] + b"\xd0\x07" + far[7:]
                 + zlib.crc32(far[:5] + b"\xd0\x07" + far[7:]).to_bytes(4, "little"))


def test_reference_parser_takes_the_vetoed_bit():
    p = ReferenceParser(2000)
    assert _feed(p, DOC_VETOED) == [replace(DOC_FRAME, vetoed=1)] and p.rejected == 0
    both = bytes.fromhex("05 0a d3 f4 01 b0 04 c2 01")       # bits 6 and 7: bit 7 rejects
    assert _feed(p, b"\xa5" + both + zlib.crc32(both).to_bytes(4, "little")) == []
    assert p.rejected == 1


def test_reference_board_vetoes_the_first_tick_only():
    # a vetoed frame of 10 ticks: the first vetoed; its repeat runs no tick; the next frame
    # (seq 6, not vetoed) none
    b = ReferenceBoard(2000)
    nxt = P.pack_request(6, 3, 0x13, 500, 1200, 450)
    results = [[b.feed(e) for e in data][-1][0] for data in (DOC_VETOED, DOC_VETOED, nxt)]
    assert results == ["run", "repeat", "run"]
    assert b.vetoed_ticks == [1] + [0] * 9 + [0] * 3 and b.ticks == 13


def test_reference_parser_busy_and_repeat():
    b = ReferenceBoard(2000)
    assert [b.feed(e) for e in DOC_REQUEST][-1] == ("run", DOC_FRAME)
    assert [b.feed(e) for e in DOC_REQUEST][-1] == ("repeat", DOC_FRAME) and b.ticks == 10
    assert [b.feed(e, ready=False) for e in DOC_REQUEST][-1] is None
    assert b.parser.rejected == 1


def test_reference_response_bytes():
    values = {f.name: 0 for f in P.RESPONSE_FIELDS}
    values.update(status=0x05, clock=0x01020304, active_0=-1, rejected=0xBEEF)
    data = response_bytes(9, values, repeat=True)
    body = (bytes([9, 0x25, 4, 3, 2, 1, 0xFF]) + bytes(10) + bytes(8) + bytes(2)
            + b"\xef\xbe" + bytes(2))
    assert data == b"\x5a" + body + zlib.crc32(body).to_bytes(4, "little")
    r = P.decode_response(data, seq=9)
    assert r.repeat and r.clock == 0x01020304 and r.active[0] == -1 and r.rejected == 0xBEEF


def test_line_model():
    # a clean line gives its bytes back; a low stop bit an error; a frame cut by an error or
    # a gap is not intact
    assert fuzz.line_events(fuzz._line_bits(DOC_REQUEST)) == list(DOC_REQUEST)
    bits = fuzz._line_bits(b"\x5a\x00")
    bits[9] = 0
    assert fuzz.line_events(bits)[0] == ERROR
    assert fuzz._contains([1] + list(DOC_REQUEST) + [GAP], DOC_REQUEST)
    assert not fuzz._contains(list(DOC_REQUEST[:5]) + [GAP] + list(DOC_REQUEST[5:]),
                              DOC_REQUEST)


def test_reference_accepts_no_corrupted_request():
    cases = fuzz.request_cases(20_000, seed=2)
    assert sum(bool(v["frames"]) for v in fuzz.reference_verdicts(cases)) == 0


def test_host_reader_accepts_no_corrupted_response():
    r = fuzz.fuzz_responses(20_000, seed=2)
    assert r["accepted"] == 0, r["accepted_by_kind"]
    assert r["intact_taken"] == r["intact_sent"] > 0
