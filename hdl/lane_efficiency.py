"""`make bench-hdl`: pipeline efficiency and Verilator speed of the controller at P = 1, 2, 4, 8.

    python -m hdl.lane_efficiency [P ...]     # default 1 2 4 8; SNN_BENCH_TICKS ticks each (2000),
                                    # OPT_FAST the C++ flags of the model (-O2)

For each P the controller (`hdl.controller.Controller(lanes=P)`, default parameters, seed 0) is
built under Verilator (cocotb, `hdl.verilated.cocotb_runner`) and, after the INIT sweep, the
fully grown network of `model.grown.grow_fully` is written into the simulator's registers and
memories (live masks, slot maps, grown wiring, maps and counts, layer-5 connections and their
ASE; every other variable is at its initial value, as in the grown golden state). Then TICKS
ticks of random frames run, and for each P it prints

    cycles/tick   measured: request cycle to ``done`` (every tick; they must all be equal)
    bound         ceil(updates / P), updates = neurons + terminals + 3 x L5 connections
                  (`hdl.schedule.updates`: every item that occupies a lane for one cycle)
    efficiency    bound / cycles
    ticks/s       simulated ticks per wall-clock second (Verilator under cocotb, one core)

and checks the run against the golden model (grown the same way, same frames): the motor output
of every tick and the whole state at the end. A mismatch fails the benchmark.
"""

from __future__ import annotations

import json
import os
import random
import sys
import time
from pathlib import Path

import numpy as np

from model import topology as T

from . import schedule

LANES = (1, 2, 4, 8)
TICKS = int(os.environ.get("SNN_BENCH_TICKS", "2000"))
SEED = 0


def _pack(values, width: int) -> int:
    out = 0
    for i, v in enumerate(values):
        out |= (int(v) & ((1 << width) - 1)) << (i * width)
    return out


def grown_layout(S, lanes: int) -> dict:
    """Slot maps of a grown golden state, as the controller's growth would have filled them
    (fixed items first, then the grown ones in index order), and the slot words (inputs as
    terminal slots)."""
    from hdl.controller import FIXED_NEURONS, FIXED_TERMINALS, slot_word
    t_fixed = list(FIXED_TERMINALS)
    t_slots = t_fixed + [k for k in range(T.N_TERMINALS) if S.t_live[k] and k not in t_fixed]
    n_fixed = list(FIXED_NEURONS)
    n_slots = n_fixed + [n for n in range(T.N_NEURONS) if S.n_live[n] and n not in n_fixed]
    c_slots = [j for j in range(T.N_L4) if S.l5_conn[j]]
    slot_of = {k: s for s, k in enumerate(t_slots)}

    def slot(k):
        return slot_of[int(k)] if k >= 0 else -1
    words = [slot_word(slot(S.n_in[n, 0]), slot(S.n_in[n, 1]), n) for n in n_slots]
    return dict(t_slots=t_slots, n_slots=n_slots, c_slots=c_slots, words=words)


def deposit(dut, S, lanes: int, H=None) -> dict:
    """Write a grown golden state's structure (and the protocol variants' state H, if given)
    into the RTL (idle, after the INIT sweep); returns the registers written and their values
    (to be read back: a name that synthesis made an alias of another signal would silently not
    take the value)."""
    from hdl.controller import N_MOVES, term_info
    from hdl.verilated.probe import Direct
    core = dut.core

    def at(name):
        return Direct.locate(core, name)
    lay = grown_layout(S, lanes)
    t_slot_of = [0] * T.N_TERMINALS
    for s, k in enumerate(lay["t_slots"]):
        t_slot_of[k] = s
    n_slot_of = [0] * T.N_NEURONS
    for s, n in enumerate(lay["n_slots"]):
        n_slot_of[n] = s
    regs = {
        "n_live": _pack(S.n_live, 1), "t_live": _pack(S.t_live, 1),
        "l5_conn": _pack(S.l5_conn, 1),
        "t_count": len(lay["t_slots"]), "n_count": len(lay["n_slots"]),
        "c_count": len(lay["c_slots"]),
    }
    for name, width in (("map2", len(at("map2")) // (2 * T.N_L2)),
                        ("map3", len(at("map3")) // (2 * T.N_L3)),
                        ("cnt2", len(at("cnt2")) // 2), ("cnt3", len(at("cnt3")) // 2)):
        regs[name] = _pack(np.asarray(getattr(S, name)).reshape(-1), width)
    if H is not None:   # model.blocks.learning.HOLD_*: winners, hold ticks, regime, out, value
        episode = getattr(core, Direct.owner("hold_winner"))
        regs["hold_winner"] = _pack(H[0:2], len(at("hold_winner")) // 2)
        regs["hold_regime"] = int(H[4]) + 1
        if hasattr(episode, "hold_ticks"):
            regs["hold_ticks"] = _pack(H[2:4], len(at("hold_ticks")) // 2)
        if hasattr(episode, "hold_out"):
            regs["hold_out"] = int(H[5])
        if hasattr(episode, "hold_value"):
            regs["hold_value"] = int(H[6])
    for name, v in regs.items():
        at(name).value = v
    c_slots = lay["c_slots"]
    for name, entries in (("t_slot", lay["t_slots"]), ("t_slot_of", t_slot_of),
                          ("n_slot_of", n_slot_of), ("c_slot", c_slots),
                          ("c_terminal_slot", [t_slot_of[T.T_L5 + j] for j in c_slots]),
                          ("connection_slot_of", [c_slots.index(j) if j in c_slots else 0
                                                  for j in range(T.N_L4)])):
        for i, v in enumerate(entries):
            at(name)[i].value = v
    for s, w in enumerate(lay["words"]):
        at(f"nw_{s % lanes}")[s // lanes].value = w
    for s, k in enumerate(lay["t_slots"]):
        at(f"ti_{s % lanes}")[s // lanes].value = term_info(k)
    for item in range(N_MOVES * len(lay["c_slots"])):     # ASE by item 3 l + m
        j = lay["c_slots"][item // N_MOVES]
        at(f"ase_{item % lanes}")[item // lanes].value = int(S.ase[j, item % N_MOVES])
    return regs


# what `deposit` writes beside what `Direct` reads
DEPOSITED = ("c_count", "t_slot_of", "n_slot_of", "c_slot", "c_terminal_slot")


def public(lanes: int) -> dict[str, tuple[str, ...]]:
    """The signals the bench reads and writes (`run_cocotb`'s ``public``)."""
    from hdl.verilated.probe import Direct
    return Direct.signals(lanes, extra=DEPOSITED)


def random_frames(rng: random.Random, n: int, d_max: int):
    frames = []
    while len(frames) < n:
        hold = rng.randrange(10, 400)
        mm = [rng.randrange(0, d_max + 1) for _ in range(3)]
        sonar, follow = rng.randrange(16), rng.randrange(2)
        frames += [(tuple(mm), sonar, follow)] * hold
    return frames[:n]


try:
    import cocotb
except ImportError:          # the build side needs only the runner
    cocotb = None

if cocotb is not None:
    from cocotb.triggers import RisingEdge
    from cocotb.utils import get_sim_time

    @cocotb.test()
    async def bench(dut):
        from hdl.controller import has_hold
        from hdl.verilated.cocotb_runner import CLOCK_PERIOD_NS, Tb
        from hdl.verilated.probe import FIELDS, Direct, compare, encode, golden_state
        from model.controller import GoldenController
        from model.grown import grow_fully
        lanes = int(os.environ["SNN_BENCH_LANES"])
        n = int(os.environ["SNN_BENCH_TICKS"])
        tb = Tb(dut)
        g = grow_fully(GoldenController(seed=SEED))
        for k in ("tick", "d_left", "d_front", "d_right", "closest_sonar", "follow", "rb_addr"):
            getattr(dut, k).value = 0
        await tb.start()
        while tb.get("rst_q") or tb.get("busy"):
            await RisingEdge(dut.clk)
        hold = has_hold(g.fixed)
        regs = deposit(dut, g.state, lanes, g.hold if hold else None)
        await RisingEdge(dut.clk)
        await RisingEdge(dut.clk)
        lost = [k for k, v in regs.items() if int(Direct.locate(dut.core, k).value) != v]
        assert not lost, f"deposited registers did not keep their values: {lost}"
        frames = random_frames(random.Random(SEED), n, g.fixed.d_max_mm)
        h = {k: getattr(dut, k) for k in ("tick", "d_left", "d_front", "d_right",
                                          "closest_sonar", "follow")}
        motor = dut.motor._handle
        cycles, moves = [], []
        t_wall = time.perf_counter()
        for mm, sonar, follow in frames:
            h["d_left"].value, h["d_front"].value, h["d_right"].value = mm
            h["closest_sonar"].value, h["follow"].value = sonar, follow
            h["tick"].value = 1
            await RisingEdge(dut.clk)
            t0 = get_sim_time("ns")
            h["tick"].value = 0
            await RisingEdge(dut.done)
            cycles.append(round((get_sim_time("ns") - t0) / CLOCK_PERIOD_NS) + 1)
            moves.append(motor.get_signal_val_long())
        wall = time.perf_counter() - t_wall
        # the golden model, same frames: motor every tick, the whole state at the end
        counts = schedule.live_counts(g.state)
        gold_moves = [int(g.run(encode(g, mm, sonar, follow), 1)) for mm, sonar, follow in frames]
        errors: list[str] = []
        bad = compare(Direct(dut, lanes, hold).read(), golden_state(g),
                      FIELDS + (("hold",) if hold else ()), n, dut._log, errors)
        motor_errors = sum(a != b for a, b in zip(moves, gold_moves))
        out = dict(lanes=lanes, ticks=n, counts=counts, cycles=sorted(set(cycles)),
                   wall_s=wall, mismatching_fields=bad, motor_errors=motor_errors,
                   motor_changes=sum(a != b for a, b in zip(gold_moves, gold_moves[1:])),
                   l5_fired=int(np.asarray(g.state.motor[2]).sum()))
        Path(os.environ["SNN_BENCH_OUT"]).write_text(json.dumps(out))
        assert bad == 0 and motor_errors == 0, errors


def measure(lanes: int, ticks: int = TICKS) -> dict:
    from hdl.controller import Controller
    from hdl.verilated.cocotb_runner import BUILD_ROOT, patched_environ, run_cocotb
    from hdl.verilated.toolchain import PCH_FIX
    from model.fixed import derive
    from model.params import DEFAULT
    # its own build directory: sharing the regression's would let a concurrent run of both
    # overwrite each other's logs and results
    name = f"bench_p{lanes}"
    out = BUILD_ROOT / name / "bench.json"
    with patched_environ(OPT_FAST=f"{os.environ.get('OPT_FAST', '-O2')} {PCH_FIX}"):
        run_cocotb(Controller(fixed=derive(DEFAULT), seed=SEED, lanes=lanes),
                   name=name, test_module="hdl.lane_efficiency", public=public(lanes),
                   extra_env={"SNN_BENCH_LANES": str(lanes), "SNN_BENCH_TICKS": str(ticks),
                              "SNN_BENCH_OUT": str(out)})
    return json.loads(out.read_text())


def main(argv: list[str]) -> None:
    chosen = [schedule.check_lanes(int(a)) for a in argv] or list(LANES)
    n, t, c = schedule.FULL_NETWORK
    print(f"fully grown network: {n} neurons, {t} synapse terminals, {c} L4 -> L5 connections; "
          f"updates per tick = {n} + {t} + 3 x {c} = {schedule.updates(n, t, c)}")
    print(f"{'P':>2} {'cycles/tick':>11} {'formula':>7} {'bound':>5} {'efficiency':>10} "
          f"{'ticks/s':>8}  check ({TICKS} ticks vs golden)")
    for lanes in chosen:
        r = measure(lanes)
        assert len(r["cycles"]) == 1, f"P={lanes}: cycles per tick varied: {r['cycles']}"
        cyc = r["cycles"][0]
        want = schedule.cycles_per_tick(*r["counts"], lanes=lanes)
        assert cyc == want, f"P={lanes}: {cyc} cycles per tick, the formula says {want}"
        bound = schedule.lower_bound(n, t, c, lanes=lanes)
        print(f"{lanes:>2} {cyc:>11} {schedule.cycles_per_tick(n, t, c, lanes=lanes):>7} "
              f"{bound:>5} {bound / cyc:>9.1%} {r['ticks'] / r['wall_s']:>8.0f}  "
              f"{r['mismatching_fields']} state mismatches, {r['motor_errors']} motor errors, "
              f"{r['motor_changes']} motor changes", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
