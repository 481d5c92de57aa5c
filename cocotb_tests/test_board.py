# amaranth: UnusedElaboratable=no
"""The board top (`hdl.link.BoardLink`: UART, parser, tick runner, controller, responder) under
cocotb + Verilator, driven through its UART pins at the real baud rate and clock, against the
golden model: the lane controller at the ULX3S's 25 MHz, and the sequencer
(`hdl.seq.SequencerController`) at the iCEBreaker's 12 MHz, both at 115200 baud, and the
sequencer at 3 000 000 baud (`CASES`; the sequencer's ticks are 8 412 cycles, so its schedule
is 48 frames of a few ticks, every injection among them). ``python -m cocotb_tests.test_board``
(make bench-board) measures the closed loop's pace over the link instead (`bench`).

The schedule is built here, outside the simulator (`build_schedule`): the sensor frames of a
closed-loop golden run on arena exp1 (`sim.loop.run_experiment`, one frame per 250 ms), sent as
requests of 250 ticks (some of 1 and 255 ticks, the first few in real-time mode: 10 ticks of 1 ms
each), and, for every request, the response a fresh `GoldenController` gives after running the
same frames for the same ticks: motor, clock, active neurons, growth counts, layer-5
connections, completions, TD epochs, episode flag. A frame is vetoed where the recorded run's
last command was not driven (the limiter changed it), every third frame that finds a learning
movement running in the golden run (where vetoed acts) and every tenth frame: the board must
raise the controller's vetoed with the request's first tick only, as the golden model applies it
to the first tick of a run. Between the requests come injections that the board must reject
or drop without touching the controller: bit-flipped frames (CRC), frames with a good CRC but
a bad field (n_ticks 0, the reserved flag bit 7, a distance above 2000 mm),
truncated frames (then the line idles past the 2-ms timeout), a frame whose stop bit is low, a
good frame sent while the previous one is still running, garbage bytes with and without a sync
byte. Every 6th request is sent again after its response (a lost response): the board must
answer with the same response, its repeat bit set, and run no tick. The expected rejected /
dropped counters come from that list (each injection's
documented effect, docs/protocol.md), the expected telemetry from the golden run that never saw
the injections: equal responses prove that no injection reached the controller's state.

The UART model wakes Python once per bit (Timer to the exact bit edge), never per clock cycle.
"""

from __future__ import annotations

import json
import os
import random
from dataclasses import replace
from pathlib import Path

import cocotb
import pytest
from cocotb.clock import Clock
from cocotb.triggers import Event, FallingEdge, Timer, with_timeout
from cocotb.utils import get_sim_time

from hdl.designs import LaneDesign, SequencerDesign
from hdl.link import protocol as P
from hdl.verilated.cocotb_runner import BUILD_ROOT, run_cocotb, stimulus_seed

BAUDS = (115_200, 3_000_000)   # the FTDI parts' usual rate and their fastest (FT231X, FT2232H)
BAUD = int(os.environ.get("SNN_BOARD_BAUD", BAUDS[0]))
TIMEOUT_MS = 2
SEED = 0                      # controller seed
PERIOD_MS = 250               # ms per recorded frame (an exp1 run of frames * 0.25 s)
REALTIME_TICKS = 10           # ticks of a real-time request, one per real millisecond
INJECT_EVERY = 4             # an injection before every 4th frame
REPEAT_EVERY = 6             # every 6th request is sent twice
# core -> the board it stands for: clock, frames (~4 ms of UART each), the first `realtime`
# requests in real-time mode, the ticks of the others (by frame index mod 50), the name
CASES = {
    "lanes": dict(clk_hz=25_000_000, frames=int(os.environ.get("SNN_BOARD_FRAMES", "60")),
                  realtime=3, ticks={7: 1, 13: 255}, default_ticks=PERIOD_MS, name="board"),
    "sequencer": dict(clk_hz=12_000_000, frames=48, realtime=2, ticks={7: 1, 13: 20},
                      default_ticks=4, name="board_sequencer"),
}
CLK_HZ = int(os.environ.get("SNN_BOARD_CLK_HZ", CASES["lanes"]["clk_hz"]))

_PS_PER_BIT = 1e12 / BAUD


# ---- schedule (pytest side) --------------------------------------------------------------------

def _expected(ctrl) -> dict:
    S = ctrl.state
    n = P._L4_PER_SIDE
    ex = {"clock": int(S.clock[0]),
          **{f"active_{c}": int(S.active[c]) for c in range(P._CLUSTERS)},
          "l2_left": int(S.cnt2[0]), "l2_right": int(S.cnt2[1]),
          "l3_left": int(S.cnt3[0]), "l3_right": int(S.cnt3[1]),
          "l5_left": int(S.l5_conn[:n].sum()), "l5_right": int(S.l5_conn[n:].sum()),
          "complete_left": int(S.complete[:n].sum()), "complete_right": int(S.complete[n:].sum()),
          "td_epochs": int(S.epoch.sum()), "episode": bool(S.ep[0])}
    # one log row per TD update; a movement finished early (stopped, vetoed) skips epochs
    assert ex["td_epochs"] >= int(S.log_n[0])
    return ex


def _flip(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    pos = rng.randrange(1, len(b))                    # the sync byte stays: a full-length frame
    b[pos] ^= 1 << rng.randrange(8)
    return bytes(b)


def build_schedule(seed: int, case: dict) -> dict:
    """Actions for the simulator and the expected responses (see the module docstring)."""
    from model.controller import GoldenController
    from model.fixed import derive
    from model.frame import SensorFrame
    from model.params import DEFAULT
    from sim.loop import run_experiment

    d_max = derive(DEFAULT).d_max_mm
    rec = run_experiment("exp1", "golden", duration_s=case["frames"] * PERIOD_MS / 1000,
                         seed=SEED, period_ms=PERIOD_MS)
    frames = [SensorFrame(float(rec.d_left[k]), float(rec.d_front[k]), float(rec.d_right[k]),
                          int(rec.closest_sonar[k]), rec.arena.follow,
                          vetoed=bool(k and rec.move[k - 1] != rec.driven[k - 1]))
              for k in range(rec.steps)]
    rng = random.Random(seed)
    golden = GoldenController(seed=SEED)
    actions, rejected, dropped = [], 0, 0
    kinds = ["flip", "n_ticks_0", "reserved_flag", "too_far", "truncated", "garbage",
             "garbage_sync", "break_outside", "break_inside", "flip", "truncated"]
    injections, vetoed = {}, 0
    for k, frame in enumerate(frames):
        # vetoed while a learning movement runs, where it acts, and now and then in any case
        if golden.state.ep[0] and k % 3 == 0 or k % 10 == 5:
            frame = replace(frame, vetoed=True)
        vetoed += frame.vetoed
        realtime = k < case["realtime"]
        n_ticks = REALTIME_TICKS if realtime else case["ticks"].get(k % 50,
                                                                    case["default_ticks"])
        req = P.Request.from_frame(frame, seq=k % 256, n_ticks=n_ticks, burst=not realtime,
                                   d_max_mm=d_max)
        good = req.encode()
        # injections before this frame
        if case.get("inject", True) and k >= INJECT_EVERY and k % INJECT_EVERY == 0:
            # every kind within 48 frames
            kind = kinds[(k // INJECT_EVERY) % len(kinds)]
            injections[kind] = injections.get(kind, 0) + 1
            idle_us = 0
            if kind == "flip":
                data, rejected = _flip(good, rng), rejected + 1
            elif kind == "n_ticks_0":
                data, rejected = P.pack_request(req.seq, 0, req.flags, req.d_left, req.d_front,
                                                req.d_right), rejected + 1
            elif kind == "reserved_flag":
                data, rejected = P.pack_request(req.seq, req.n_ticks,
                                                req.flags | P.FLAG_RESERVED, req.d_left,
                                                req.d_front, req.d_right), rejected + 1
            elif kind == "too_far":
                data, rejected = P.pack_request(req.seq, req.n_ticks, req.flags, req.d_left,
                                                d_max + 1, 0xFFFF), rejected + 1
            elif kind == "truncated":
                data, rejected = good[:rng.randrange(1, len(good))], rejected + 1
                idle_us = TIMEOUT_MS * 1000 + 500
            elif kind == "garbage":
                data = bytes(rng.choice([b for b in range(256) if b != P.SYNC_REQUEST])
                             for _ in range(rng.randrange(1, 40)))
                dropped += len(data)
            elif kind == "garbage_sync":
                pre = bytes(rng.choice([b for b in range(256) if b != P.SYNC_REQUEST])
                            for _ in range(3))
                data = pre + bytes([P.SYNC_REQUEST]) + bytes(rng.randrange(256) for _ in range(4))
                dropped, rejected = dropped + len(pre), rejected + 1
                idle_us = TIMEOUT_MS * 1000 + 500
            elif kind == "break_outside":
                data, dropped = None, dropped + 1
            elif kind == "break_inside":
                data, rejected = good[:4], rejected + 1
            actions.append({"kind": "inject", "what": kind, "bytes": data.hex() if data else "",
                            "break": kind.startswith("break"), "idle_us": idle_us})
        after = []
        if k == 1 and case.get("inject", True):   # a request while this one runs: rejected
            after = [good.hex()]
            rejected += 1
            injections["while_busy"] = 1
        move = golden.run(frame, n_ticks)
        expect = _expected(golden)
        expect.update(motor=int(move), overrun=False, repeat=False, rejected=rejected % 65536,
                      dropped=dropped % 65536)
        actions.append({"kind": "frame", "seq": req.seq, "bytes": good.hex(), "n_ticks": n_ticks,
                        "realtime": realtime, "after": after, "expect": expect})
        if case.get("inject", True) and k % REPEAT_EVERY == REPEAT_EVERY - 1:
            # the same request again (its response lost): the stored response, repeat set, and
            # no tick run (the next frame's expected clock counts only the golden run's ticks)
            injections["repeat"] = injections.get("repeat", 0) + 1
            actions.append({"kind": "frame", "seq": req.seq, "bytes": good.hex(), "n_ticks": 0,
                            "realtime": False, "after": [], "expect": dict(expect, repeat=True)})
    return {"actions": actions, "injections": injections, "frames": len(frames),
            "vetoed": vetoed, "ticks": int(golden.ticks), "tick_ms": case["tick_ms"]}


# ---- simulation side ---------------------------------------------------------------------------

class Uart:
    """Host end of the line: a transmitter on ``rx`` and a receiver on ``tx``, bit-timed."""

    def __init__(self, dut):
        self.rx, self.tx = dut.rx, dut.tx
        self.rx.value = 1
        self.received: list[tuple[int, int]] = []      # (byte, start-bit time in ps)
        self.framing_errors = 0
        self.got = Event()
        self.sent_end_ps = 0

    async def _bit_edges(self, levels):
        start = get_sim_time("ps")
        for i, level in enumerate(levels):
            self.rx.value = level
            target = start + round((i + 1) * _PS_PER_BIT)
            await Timer(target - get_sim_time("ps"), unit="ps")

    async def send(self, data: bytes):
        levels = []
        for byte in data:
            levels += [0] + [(byte >> b) & 1 for b in range(8)] + [1]
        await self._bit_edges(levels)
        self.sent_end_ps = get_sim_time("ps")

    async def send_break_byte(self):
        """A byte whose stop bit is low (ten low bits), then two idle bits."""
        await self._bit_edges([0] * 10 + [1, 1])

    async def idle(self, us: float):
        if us > 0:
            await Timer(round(us * 1e6), unit="ps")

    async def monitor(self):
        while True:
            await FallingEdge(self.tx)
            t0 = get_sim_time("ps")
            await Timer(round(1.5 * _PS_PER_BIT), unit="ps")
            byte = 0
            for b in range(8):
                byte |= int(self.tx.value) << b
                await Timer(round(_PS_PER_BIT), unit="ps")
            if not int(self.tx.value):
                self.framing_errors += 1
            self.received.append((byte, t0))
            self.got.set()

    async def response(self, start: int, timeout_us: float):
        """The RESPONSE_LENGTH bytes from received[start]; raises on timeout."""
        async def wait():
            while len(self.received) < start + P.RESPONSE_LENGTH:
                self.got.clear()
                await self.got.wait()
        await with_timeout(wait(), round(timeout_us * 1e6), "ps")
        return self.received[start:start + P.RESPONSE_LENGTH]


@cocotb.test()
async def board_link(dut):
    schedule = json.loads(Path(os.environ["SNN_BOARD_SCHEDULE"]).read_text())
    uart = Uart(dut)
    Clock(dut.clk, 10**9 // CLK_HZ, unit="ns").start()
    dut.rst.value = 1
    await Timer(200, unit="ns")
    dut.rst.value = 0
    cocotb.start_soon(uart.monitor())
    await uart.idle(100)
    mismatches, frames, byte_ms = [], 0, 10 / BAUD * 1e3
    latencies = []
    burst_ticks, burst_ps = 0, 0            # closed-loop pace: burst frames, request to response
    for act in schedule["actions"]:
        if act["kind"] == "inject":
            if act["bytes"]:
                await uart.send(bytes.fromhex(act["bytes"]))
            if act["break"]:
                await uart.send_break_byte()
            await uart.idle(act["idle_us"] + 200)
            continue
        start = len(uart.received)
        t_send = get_sim_time("ps")
        await uart.send(bytes.fromhex(act["bytes"]))
        end_ps = uart.sent_end_ps
        for extra in act["after"]:
            await uart.send(bytes.fromhex(extra))
        run_ms = act["n_ticks"] * (1.0 if act["realtime"] else 2 * schedule["tick_ms"])
        got = await uart.response(start, (run_ms + P.RESPONSE_LENGTH * byte_ms + 5) * 1e3)
        resp = P.decode_response(bytes(b for b, _ in got), seq=act["seq"])
        if not act["realtime"] and act["n_ticks"]:
            burst_ticks += act["n_ticks"]
            burst_ps += got[-1][1] + round(10 * _PS_PER_BIT) - t_send
        if act["realtime"]:
            latencies.append((got[0][1] - end_ps) / 1e9)        # ms
        seen = dict(resp.fields, motor=int(resp.motor), overrun=resp.overrun,
                    episode=resp.episode, repeat=resp.repeat)
        bad = {k: (seen[k], v) for k, v in act["expect"].items() if seen[k] != v}
        if bad:
            mismatches.append((act["seq"], frames, bad))
            if len(mismatches) <= 5:
                dut._log.error(f"frame {frames} (seq {act['seq']}): (board, golden) {bad}")
        frames += 1
        if frames % 25 == 0:
            dut._log.info(f"{frames} frames, clock {resp.clock}, {len(mismatches)} mismatches")
    await uart.idle(3000)
    if os.environ.get("SNN_BOARD_RESULTS"):
        Path(os.environ["SNN_BOARD_RESULTS"]).write_text(json.dumps(
            {"burst_ticks": burst_ticks, "burst_s": burst_ps / 1e12, "baud": BAUD}))
    extra = len(uart.received) - frames * P.RESPONSE_LENGTH
    last = schedule["actions"][-1]["expect"]
    dut._log.info(f"{frames} frames ({schedule['vetoed']} vetoed), {schedule['ticks']} ticks, "
                  f"injections "
                  f"{schedule['injections']}, rejected {last['rejected']}, dropped "
                  f"{last['dropped']}, real-time latencies (ms) "
                  f"{[round(x, 3) for x in latencies]}, sim time "
                  f"{get_sim_time('ms'):.1f} ms")
    assert uart.framing_errors == 0, f"{uart.framing_errors} response bytes without a stop bit"
    assert extra == 0, f"{extra} response bytes beyond one response per good frame"
    assert not mismatches, f"{len(mismatches)} of {frames} responses differ from golden"
    # the real-time frames: n ticks, one per millisecond strobe, the first within 1 ms, the
    # response after the last one's tick
    tick_ms = schedule["tick_ms"]
    for lat in latencies:
        assert REALTIME_TICKS - 1 + tick_ms <= lat <= REALTIME_TICKS + tick_ms + 0.2, \
            f"latency {lat} ms"


def run_board(core: str, baud: int, case: dict | None = None, *, suffix: str = "",
              results: Path | None = None):
    from hdl.link import BoardLink

    case = CASES[core] if case is None else case
    design = {d.name: d for d in (LaneDesign, SequencerDesign)}[core](seed=SEED)
    top = BoardLink(design=design, clk_hz=case["clk_hz"], baud=baud, timeout_ms=TIMEOUT_MS)
    # a fully grown tick's time: the lane controller's (at P = 1), the sequencer's fixed one
    tick_ms = 1e3 * design.max_cycles_per_tick / case["clk_hz"]
    name = case["name"] + ("" if baud == BAUDS[0] else f"_{baud}") + suffix
    build_dir = BUILD_ROOT / name
    build_dir.mkdir(parents=True, exist_ok=True)
    schedule = build_schedule(stimulus_seed(), dict(case, tick_ms=tick_ms))
    path = build_dir / "schedule.json"
    path.write_text(json.dumps(schedule))
    env = {"SNN_BOARD_SCHEDULE": str(path), "SNN_BOARD_CLK_HZ": str(case["clk_hz"]),
           "SNN_BOARD_BAUD": str(baud)}
    if results is not None:
        env["SNN_BOARD_RESULTS"] = str(results)
    run_cocotb(top, name=name, test_module="cocotb_tests.test_board", extra_env=env)


# the lane controller's 25 MHz (ULX3S) does not reach 3 000 000 baud within the receiver's 2 %
# (a divisor of 8.33): the fast line is run on the sequencer's 12 MHz (iCEBreaker, divisor 4)
@pytest.mark.parametrize("core, baud", [("lanes", BAUDS[0]), ("sequencer", BAUDS[0]),
                                        ("sequencer", BAUDS[1])])
def test_board(core, baud):
    run_board(core, baud)


def bench(frames: int = 30) -> list[dict]:
    """The closed loop's pace over the link: 10-tick burst requests (one 10-ms physics step
    each, exp1's frames), request start to response end on the simulated board top; the
    real-time factor is model time over that (the host's own time not counted)."""
    out = []
    for core, baud in (("lanes", BAUDS[0]), ("sequencer", BAUDS[0]), ("sequencer", BAUDS[1])):
        case = dict(CASES[core], frames=frames, realtime=0, ticks={}, default_ticks=10,
                    inject=False)
        results = BUILD_ROOT / f"bench_{core}_{baud}.json"
        run_board(core, baud, case, suffix="", results=results)
        r = json.loads(results.read_text())
        out.append({"core": core, "clk_mhz": case["clk_hz"] / 1e6, "baud": baud,
                    "ticks": r["burst_ticks"], "seconds": r["burst_s"],
                    "real_time_factor": r["burst_ticks"] / 1000 / r["burst_s"]})
    return out


if __name__ == "__main__":
    for r in bench():
        print(f"{r['core']:9s} {r['clk_mhz']:4.0f} MHz {r['baud']:>9d} baud: {r['ticks']} ticks "
              f"in {r['seconds'] * 1e3:.1f} ms over the link: real-time factor "
              f"{r['real_time_factor']:.2f}")
