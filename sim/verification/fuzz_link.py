"""Differential fuzzing of the link (docs/protocol.md, "Where it is tested").

    python -m sim.verification.fuzz_link [--requests 100000] [--responses 100000] [--seed 0]
                                                                    (make fuzz-link)

Requests: seeded corrupted requests, each derived from good ones (`corrupt_request`: random
bytes, 1-16 flipped bits, a burst on the line in its bit order — start bit, data LSB first,
stop bit — decoded as the board's receiver would, bytes inserted or deleted inside the frame,
a truncated frame, a truncated frame merged with the next, a field out of range under a good
CRC), each followed by an idle gap past the timeout. They go through the reference parser
(`hdl.link.reference`) and the Verilated `FrameParser` (cocotb, `cocotb_tests.test_board_fuzz`):
the verdicts (frames accepted with their fields, rejected and dropped counts) must be
identical case by case, and no case may be accepted. Responses: corrupted the same ways (and a
good CRC on a wrong seq or a reserved status bit) through the host's reader
(`sim.backends.board.ResponseScanner`, which hunts for the sync byte and decodes): none may be
taken for the response that was asked for.
"""

from __future__ import annotations

import json
import random
import sys
import time

from hdl.link import protocol as P
from hdl.link.reference import ERROR, GAP, ReferenceParser, response_bytes

__all__ = ["REQUEST_KINDS", "RESPONSE_KINDS", "good_request", "corrupt_request",
           "corrupt_response", "line_events", "reference_verdicts", "fuzz_responses",
           "PARSER_TIMEOUT", "D_MAX_MM"]

D_MAX_MM = 2000              # FixedParams.d_max_mm of the default parameters
PARSER_TIMEOUT = 16          # cycles: the Verilated parser's inter-byte timeout
REQUEST_KINDS = ("random", "flips", "burst", "insert", "delete", "truncate", "merge",
                 "bad_field")
RESPONSE_KINDS = ("random", "flips", "burst", "insert", "delete", "truncate", "merge",
                  "wrong_seq", "reserved_status")


def good_request(rng: random.Random) -> bytes:
    return P.pack_request(rng.randrange(256), rng.randrange(1, 256),
                          rng.randrange(1 << P.FLAG_SONAR_BITS)
                          | rng.choice((0, P.FLAG_FOLLOW)) | rng.choice((0, P.FLAG_BURST))
                          | rng.choice((0, P.FLAG_VETOED)),
                          *(rng.randrange(D_MAX_MM + 1) for _ in range(3)))


def _line_bits(data: bytes) -> list[int]:
    """8N1 on the line: start bit 0, data bits LSB first, stop bit 1, per byte."""
    bits = []
    for b in data:
        bits += [0] + [(b >> i) & 1 for i in range(8)] + [1]
    return bits


def line_events(bits: list[int], *, error_byte: int | None = None) -> list[int]:
    """What an 8N1 receiver sampling each bit in its middle makes of a line (idle high after
    it): bytes, and `ERROR` for a low stop bit (or ``error_byte``, as a host's port gives one),
    after which the receiver waits for the line to go high."""
    bits = list(bits) + [1] * 10
    out, i = [], 0
    while i < len(bits) - 10:
        if bits[i]:
            i += 1
            continue
        byte = sum(bit << k for k, bit in enumerate(bits[i + 1:i + 9]))
        if bits[i + 9]:
            out.append(byte)
            i += 10
        else:
            out.append(ERROR if error_byte is None else error_byte)
            i += 9
            while i < len(bits) and not bits[i]:
                i += 1
    return out


def _flips(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for pos in rng.sample(range(8 * len(b)), rng.randint(1, 16)):
        b[pos // 8] ^= 1 << (pos % 8)
    return bytes(b)


def _burst_bits(data: bytes, rng: random.Random) -> list[int]:
    """The line of ``data`` with a burst of 2-32 bits (first and last flipped) on it."""
    bits = _line_bits(data)
    n = rng.randint(2, min(32, len(bits)))
    start = rng.randrange(len(bits) - n + 1)
    pattern = [1] + [rng.randrange(2) for _ in range(n - 2)] + [1]
    for k, f in enumerate(pattern):
        bits[start + k] ^= f
    return bits


def _insert(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        b.insert(rng.randrange(1, len(b)), rng.randrange(256))
    return bytes(b)


def _delete(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        del b[rng.randrange(1, len(b))]
    return bytes(b)


def _contains(events: list[int], frame: bytes) -> bool:
    """Does ``frame`` arrive intact (as consecutive bytes) among the events?"""
    line = bytes(e if e < 256 else 0 for e in events)
    marks = [i for i, e in enumerate(events) if e >= 256]
    start = line.find(frame)
    while start >= 0:
        if not any(start <= m < start + len(frame) for m in marks):
            return True
        start = line.find(frame, start + 1)
    return False


def corrupt_request(kind: str, rng: random.Random) -> list[int]:
    """One corrupted request as receiver events, ending with a gap past the timeout. A
    corruption that leaves the request intact somewhere in the stream (e.g. a truncated frame
    whose missing byte is the next frame's sync byte) is drawn again: it is not corrupted."""
    while True:
        good = good_request(rng)
        events = _corrupt(kind, good, rng)
        if kind == "bad_field" or not _contains(events, good):
            return events + [GAP]


def _corrupt(kind: str, good: bytes, rng: random.Random) -> list[int]:
    if kind == "random":
        data = bytes(rng.randrange(256) for _ in range(rng.randint(1, 3 * P.REQUEST_LENGTH)))
        if rng.random() < 0.5:
            data = bytes([P.SYNC_REQUEST]) + data
        events = list(data)
    elif kind == "flips":
        events = list(_flips(good, rng))
    elif kind == "burst":
        events = line_events(_burst_bits(good, rng))
    elif kind == "insert":
        events = list(_insert(good, rng))
    elif kind == "delete":
        events = list(_delete(good, rng))
    elif kind == "truncate":
        events = list(good[:rng.randrange(1, len(good))])
    elif kind == "merge":               # a truncated frame, the next one right behind it
        events = list(good[:rng.randrange(1, len(good))] + good_request(rng))
    elif kind == "bad_field":
        seq, n_ticks = rng.randrange(256), rng.randrange(1, 256)
        flags = rng.randrange(256) & ~P.FLAG_RESERVED
        d = [rng.randrange(D_MAX_MM + 1) for _ in range(3)]
        what = rng.randrange(3)
        if what == 0:
            n_ticks = 0
        elif what == 1:
            flags |= P.FLAG_RESERVED
        else:
            d[rng.randrange(3)] = rng.randrange(D_MAX_MM + 1, 1 << 16)
        events = list(P.pack_request(seq, n_ticks, flags, *d))
    else:
        raise ValueError(f"unknown request corruption {kind!r}")
    return events


def request_cases(n: int, seed: int) -> list[tuple[str, list[int]]]:
    rng = random.Random(seed)
    return [(kind, corrupt_request(kind, rng))
            for kind in (REQUEST_KINDS[i % len(REQUEST_KINDS)] for i in range(n))]


def reference_verdicts(cases) -> list[dict]:
    """Per case: the frames accepted (their fields) and the rejected / dropped counts."""
    ref = ReferenceParser(D_MAX_MM)
    out = []
    for _kind, events in cases:
        n_acc, rej, drop = len(ref.accepted), ref.rejected, ref.dropped
        for e in events:
            ref.feed(e)
        out.append({"frames": [list(vars(f).values()) for f in ref.accepted[n_acc:]],
                    "rejected": ref.rejected - rej, "dropped": ref.dropped - drop})
    return out


def rtl_verdicts(cases, *, name: str = "board_fuzz") -> list[dict]:
    """The same verdicts from the Verilated `FrameParser` (cocotb_tests.test_board_fuzz)."""
    from hdl.link.parser import FrameParser
    from hdl.verilated.cocotb_runner import BUILD_ROOT, run_cocotb
    build = BUILD_ROOT / name
    build.mkdir(parents=True, exist_ok=True)
    stim, result = build / "cases.json", build / "verdicts.json"
    stim.write_text(json.dumps({"cases": [events for _k, events in cases],
                                "gap_cycles": PARSER_TIMEOUT + 8}))
    result.unlink(missing_ok=True)
    run_cocotb(FrameParser(d_max_mm=D_MAX_MM, timeout=PARSER_TIMEOUT), name=name,
               test_module="cocotb_tests.test_board_fuzz",
               extra_env={"SNN_FUZZ_CASES": str(stim), "SNN_FUZZ_VERDICTS": str(result)})
    return json.loads(result.read_text())


def fuzz_requests(n: int, seed: int) -> dict:
    """Reference against RTL on ``n`` corrupted requests: counts per kind and disagreements."""
    cases = request_cases(n, seed)
    ref = reference_verdicts(cases)
    rtl = rtl_verdicts(cases)
    accepted = {k: 0 for k in REQUEST_KINDS}
    for (kind, _), r in zip(cases, ref):
        accepted[kind] += bool(r["frames"])
    differ = [i for i, (a, b) in enumerate(zip(ref, rtl)) if a != b]
    return {"cases": n, "accepted": sum(accepted.values()), "accepted_by_kind": accepted,
            "rtl_accepted": sum(bool(r["frames"]) for r in rtl), "rtl_cases": len(rtl),
            "differ": len(differ), "first_differ": [(i, cases[i], ref[i], rtl[i])
                                                    for i in differ[:3]]}


def _good_response(rng: random.Random, seq: int) -> bytes:
    values = {}
    for f in P.RESPONSE_FIELDS:
        lo, hi = (-(1 << (8 * f.size - 1)), 1 << (8 * f.size - 1)) if f.signed \
            else (0, 1 << (8 * f.size))
        values[f.name] = rng.randrange(lo, hi)
    values["status"] &= P.STATUS_MOTOR | P.STATUS_OVERRUN | P.STATUS_EPISODE
    return response_bytes(seq, values, repeat=rng.random() < 0.1)


def corrupt_response(kind: str, rng: random.Random, seq: int) -> bytes:
    """One corrupted response to ``seq`` as the host's port delivers it (a byte with a low stop
    bit arrives as 0x00); drawn again if the response is still there intact."""
    while True:
        good = _good_response(rng, seq)
        data = _corrupt_response(kind, good, rng, seq)
        if good not in data:
            return data


def _corrupt_response(kind: str, good: bytes, rng: random.Random, seq: int) -> bytes:
    if kind == "random":
        return bytes(rng.randrange(256) for _ in range(rng.randint(1, 3 * P.RESPONSE_LENGTH)))
    if kind == "flips":
        return _flips(good, rng)
    if kind == "burst":
        return bytes(line_events(_burst_bits(good, rng), error_byte=0))
    if kind == "insert":
        return _insert(good, rng)
    if kind == "delete":
        return _delete(good, rng)
    if kind == "truncate":
        return good[:rng.randrange(1, len(good))]
    if kind == "merge":              # a truncated response, then one to another seq
        return good[:rng.randrange(1, len(good))] + _good_response(rng, (seq + 1) % 256)
    if kind == "wrong_seq":
        return _good_response(rng, (seq + rng.randrange(1, 256)) % 256)
    if kind == "reserved_status":
        b = bytearray(good)
        b[2] |= rng.choice((0x40, 0x80, 0xC0))
        body = bytes(b[1:-P.CRC_BYTES])
        return bytes([P.SYNC_RESPONSE]) + body + P.crc_bytes(body)
    raise ValueError(f"unknown response corruption {kind!r}")


def fuzz_responses(n: int, seed: int) -> dict:
    """``n`` corrupted responses through the host's reader: how many it takes as the answer."""
    from sim.backends.board import ResponseScanner
    rng = random.Random(seed)
    accepted = {k: 0 for k in RESPONSE_KINDS}
    good = 0
    for i in range(n):
        kind = RESPONSE_KINDS[i % len(RESPONSE_KINDS)]
        seq = rng.randrange(256)
        accepted[kind] += ResponseScanner(seq).feed(corrupt_response(kind, rng, seq)) is not None
        if i % 1000 == 0:            # the reader does take an intact one
            good += ResponseScanner(seq).feed(_good_response(rng, seq)) is not None
    return {"cases": n, "accepted": sum(accepted.values()), "accepted_by_kind": accepted,
            "intact_taken": good, "intact_sent": -(-n // 1000)}


def main(argv=None) -> int:
    from sim.cli import Parser, positive_int
    ap = Parser(prog="python -m sim.verification.fuzz_link", description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=positive_int, default=100_000)
    ap.add_argument("--responses", type=positive_int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    req = fuzz_requests(args.requests, args.seed)
    t1 = time.perf_counter()
    resp = fuzz_responses(args.responses, args.seed)
    t2 = time.perf_counter()
    print(f"{req['cases']} corrupted requests, {req['accepted']} accepted "
          f"(reference; Verilated FrameParser: {req['rtl_accepted']} accepted, verdicts differ "
          f"in {req['differ']} of {req['rtl_cases']} cases; {t1 - t0:.0f} s)")
    print(f"  by kind: {req['accepted_by_kind']}")
    print(f"{resp['cases']} corrupted responses, {resp['accepted']} accepted "
          f"(host reader; intact ones taken: {resp['intact_taken']} of {resp['intact_sent']}; "
          f"{t2 - t1:.0f} s)")
    print(f"  by kind: {resp['accepted_by_kind']}")
    for d in req["first_differ"]:
        print(f"  differs: {d}")
    ok = (req["accepted"] == 0 and req["rtl_accepted"] == 0 and req["differ"] == 0
          and req["rtl_cases"] == req["cases"] and resp["accepted"] == 0
          and resp["intact_taken"] == resp["intact_sent"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
