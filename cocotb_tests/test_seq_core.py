# amaranth: UnusedElaboratable=no
"""SequencerCore (`hdl.seq.core`) against the reference interpreter `hdl.seq.isa.Machine`.

The program is a construction parameter of the core (its instruction ROM), so each program is
one Verilator build: the pytest side writes it (with the ROM and the tick entry) to a JSON case
file in the build directory, which the cocotb side reads (SEQ_CORE_CASE). SEED=n changes every
program and stimulus.

Random programs (`ProgramGen`, three shapes: `RANDOM_CASES`): every op, with the fields an op
ignores random, immediates at their extremes, MUL with random sh / rnd on operands near +-2^47
and +-2^31 (ROM tables), loads and stores at RAM and ROM addresses through r0, pointer
registers, a far pointer (the address adder's carries) and the loop index, PRED regions taken
and not taken (conditions from SLT / SEQ / the frame; r0: always; r31: the first iteration),
nested, ending at a loop body's end or just before HALT, nullified HALTs, LOOPs with bodies
reading r31 and registers carried across iterations. Legal by construction: each register's
ready slot (`isa.latency` after its writers; in a loop body also the distance from the previous
iteration's write) is tracked and reads are placed at or after it, often exactly there (every
forwarding distance), padded with NOPs; each program is run on `Machine` first (it raises on any
violation). Every run (init, then ticks with random frames, the inputs changing while busy, some
requested in the previous run's ``done`` cycle) ends by storing every register to RAM, then
writes a few registers that the next tick reads in its first slots. After each run ``done``
exactly ``slots + DONE_DELAY`` cycles after the request (``busy`` high until then) and
``motor``; after each burst of runs the whole RAM through the readback port.

Directed program: every ALU op and MUL (sh 0-63, with and without rounding, B an immediate
too) on every pair from a table of extremes (the frame picks the pair: data-dependent load
addresses), PRED regions of length 0, 1 and 600, nested, ending at a body's end, before a LOOP
or just before HALT, on r31, a HALT in a region, LOOPs of count 1 and of body 2, back to back,
writes to r0 by every writing op; then the init run's timing, the whole ROM region through the
readback port (zeros past the table), ticks requested during a tick and (after a reset) during
the init run: ``overrun``, sticky, and the request ignored. Mismatches are counted, must be 0.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import cocotb
import pytest

from hdl.seq import isa
from hdl.seq.core import FRAME_WIDTHS, SequencerCore
from hdl.seq.isa import Insn, Machine, Op, latency
from hdl.verilated.cocotb_runner import BUILD_ROOT, Tb, run_cocotb, stimulus_seed

CASE_ENV = "SEQ_CORE_CASE"
N_DATA = 27                     # r1-r27 hold data; r28-r30 are pointers (values known here)
P_FAR, P_ROM, P_RAM = 28, 29, 30
POINTERS = (P_FAR, P_ROM, P_RAM)
DUMP_BASE = isa.RAM_DEPTH - 32  # a run stores r1-r30 to DUMP_BASE + r
CARRY_BASE = DUMP_BASE - 16     # a tick first stores the registers the previous run wrote last
CARRY_REGS = (1, 2, 3, 4)
ROM_LEN = 300
IMM_MIN, IMM_MAX = -(1 << (isa.IMM_BITS - 1)), (1 << (isa.IMM_BITS - 1)) - 1
ALU_OPS = (Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ)
PRODUCTS, ALU_RESULTS = 200, 400        # directed: where a tick stores its results
MUL_SHIFTS = (0, 1, 2, 15, 16, 17, 30, 31, 32, 33, 46, 47, 48, 49, 62, 63)
RANDOM_CASES = {        # name: (seed offset, init items, tick items, ticks, loop weight)
    "seq_core_rand_a": (0, 150, 700, 40, 1.0),
    "seq_core_rand_b": (1, 60, 350, 60, 3.0),
    "seq_core_rand_c": (2, 400, 1500, 20, 0.4),
}
MAX_TICK_SLOTS = 1 << 16


def extremes() -> list[int]:
    """Operands at the edges of 48- and 32-bit two's complement."""
    p47, p31, p32 = 1 << 47, 1 << 31, 1 << 32
    return [0, 1, -1, 2, -2, 3, p47 - 1, -p47, -p47 + 1, p47 - 2, p47 >> 1, -(p47 >> 1),
            p31 - 1, -p31, p31, -p31 - 1, p31 + 1, p32 - 1, p32, -p32, p32 + 1, (1 << 16) - 1,
            1 << 15, -(1 << 15), (1 << 19) - 1, -(1 << 19), 0x555555555555,
            -0x2AAAAAAAAAAB, 0x7FFF0000FFFF, -0x7FFF00010000, 12345678901, -98765432109]


def rom_table(rng: random.Random, n: int = ROM_LEN, far: int = 0) -> list[int]:
    """ROM words: the extremes, the far pointer (word 0 is far), random words of every size."""
    words = [far] + extremes()
    while len(words) < n:
        k = rng.choice((4, 8, 16, 20, 31, 32, 33, 40, 47, 48))
        words.append(isa.wrap(rng.getrandbits(k) - (1 << (k - 1)) * rng.randrange(2)))
    return words[:n]


def rand_imm(rng: random.Random) -> int:
    r = rng.random()
    if r < 0.15:
        return rng.choice((IMM_MIN, IMM_MAX, IMM_MIN + 1, IMM_MAX - 1, 0, 1, -1))
    if r < 0.4:
        return rng.randint(-8, 8)
    return rng.randint(IMM_MIN, IMM_MAX)


class ProgramGen:
    """Emits instructions run by run, tracking each register's ready slot (`isa.latency` after
    its writers) and the PRED regions, so that every emitted read is legal; `put` pads with NOPs
    until it is.

    Slots are static (nullified instructions take theirs; HALTs other than a run's last are
    only ever placed in an always-taken region), so one counter follows the whole run. A write
    moves the ready slot only later (a nullified write or a false CMOV leaves the earlier
    writer's pending). In a loop body (length L) a read at position i of a register written at
    position j >= i of the body (the previous iteration's write) is L - j + i slots after it: a
    write is refused when that is under its latency."""

    def __init__(self, rng: random.Random, rom: list[int], loop_weight: float = 1.0):
        self.rng = rng
        self.rom = rom
        self.code: list[Insn] = []
        self.loop_weight = loop_weight
        self.far = rom[0]
        self.ptr: dict[int, int] = {}

    # -- bookkeeping -----------------------------------------------------------------------------
    def start_run(self):
        self.slot = 0
        self.ready = [0] * isa.N_REGS
        self.horizon = -1           # last slot a PRED region issued so far may cover
        self.loop = None
        self.flags: set[int] = set()
        return len(self.code)

    def can_read(self, r: int) -> bool:
        if r == isa.R_INDEX:
            return self.loop is not None
        return self.ready[r] <= self.slot

    def write_ok(self, r: int, op: Op, reads=()) -> bool:
        if r in (0, isa.R_INDEX):
            return r == 0
        lp = self.loop
        if lp is None:
            return True
        seen = [lp["minread"][r]] if r in lp["minread"] else []
        seen += [lp["pos"] for q in reads if q == r]
        return not seen or lp["L"] - lp["pos"] + min(seen) >= latency(op)

    def in_region(self) -> bool:
        return self.slot <= self.horizon

    def emit(self, i: Insn) -> None:
        for r in i.reads():
            assert self.can_read(r), (i, r, self.slot, self.ready[r])
            if self.loop is not None and r not in (0, isa.R_INDEX):
                self.loop["minread"].setdefault(r, self.loop["pos"])
        w = i.writes()
        if w is not None:
            assert w != isa.R_INDEX and self.write_ok(w, i.op), (i, self.slot)
            lat = latency(i.op)
            self.ready[w] = max(self.ready[w], self.slot + lat)
            if self.loop is not None:
                last = self.loop["lastwrite"]
                last[w] = max(last.get(w, 0), self.loop["pos"] + lat)
            if i.op in (Op.SLT, Op.SEQ) or (i.op == Op.IN and i.imm == 4):
                self.flags.add(w)
            else:
                self.flags.discard(w)
        if i.op == Op.PRED and i.imm > 0 and not (i.rb == P_ROM and P_ROM in self.ptr):
            self.horizon = max(self.horizon, self.slot + i.imm)
        self.code.append(i)
        self.slot += 1
        lp = self.loop
        if lp is not None:
            lp["pos"] += 1
            if lp["pos"] == lp["L"]:
                assert self.horizon < self.slot
                self.loop = None
                base = lp["s0"] + (lp["C"] - 1) * lp["L"]
                for r, j in lp["lastwrite"].items():
                    self.ready[r] = max(self.ready[r], base + j)
                self.slot = lp["s0"] + lp["C"] * lp["L"]

    def nop(self) -> None:
        self.emit(self.random_nop())

    def put(self, i: Insn) -> None:
        """Emit i after as many NOPs as its reads need (outside a loop body)."""
        while not all(self.can_read(r) for r in i.reads()):
            assert self.loop is None or self.loop["pos"] < self.loop["L"] - 1
            self.nop()
        self.emit(i)

    def leave_regions(self) -> None:
        while self.in_region():
            self.nop()

    # -- random fields ---------------------------------------------------------------------------
    def random_nop(self) -> Insn:
        r = self.rng
        return Insn(Op.NOP, r.randrange(32), r.randrange(32), r.randrange(32), r.randrange(64),
                    bool(r.getrandbits(1)), bool(r.getrandbits(1)), rand_imm(r))

    def src(self, *, prefer_flag: bool = False, allow_index: bool = True) -> int | None:
        rng = self.rng
        if prefer_flag and rng.random() < 0.6:
            flags = [f for f in self.flags if self.can_read(f)]
            if flags:
                return rng.choice(flags)
        if allow_index and self.loop is not None and rng.random() < 0.2:
            return isa.R_INDEX
        ok = [r for r in range(isa.R_INDEX) if self.can_read(r)]
        fresh = [r for r in ok if self.ready[r] >= self.slot - 1 and r]
        if fresh and rng.random() < 0.35:
            return rng.choice(fresh)        # read as soon as allowed
        data = [r for r in ok if 0 < r <= N_DATA]
        if data and rng.random() < 0.85:
            return rng.choice(data)
        return rng.choice(ok) if ok else None

    def dst(self, op: Op, reads=()) -> int | None:
        rng = self.rng
        if rng.random() < 0.04:
            return 0
        for _ in range(8):
            r = rng.randint(1, N_DATA)
            if self.write_ok(r, op, reads):
                return r
        return None

    def address(self, *, store: bool) -> tuple[int, int] | None:
        """(base register, imm) of a legal RAM (store) or RAM / ROM (load) address."""
        rng = self.rng
        rom = not store and rng.random() < 0.45
        lo, hi = ((isa.ROM_BASE, isa.ROM_BASE + isa.ROM_DEPTH - 1) if rom
                  else (0, isa.RAM_DEPTH - 1))
        if rom and rng.random() < 0.8:
            hi = isa.ROM_BASE + len(self.rom) - 1      # mostly inside the table
        if rng.random() < 0.1:
            t = rng.choice((lo, hi))
        else:
            t = rng.randint(lo, hi)
        choices = [0] + [p for p in POINTERS if p in self.ptr and self.can_read(p)]
        if self.loop is not None:
            span = (self.loop["C"] - 1) * self.loop["step"]
            if span <= hi - lo:
                choices += [isa.R_INDEX] * 3
        base = rng.choice(choices)
        if base == isa.R_INDEX:
            span = (self.loop["C"] - 1) * self.loop["step"]
            return base, rng.randint(lo, hi - span)
        imm = t - (self.ptr[base] if base else 0)
        if not IMM_MIN <= imm <= IMM_MAX:
            return 0, t
        return base, imm

    def random_insn(self) -> Insn:
        rng = self.rng
        R = lambda: rng.randrange(32)  # noqa: E731  (an ignored field)
        B = lambda: bool(rng.getrandbits(1))  # noqa: E731
        ops = [Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ, Op.CMOV, Op.MUL,
               Op.LD, Op.ST, Op.IN, Op.OUT, Op.PRED, Op.NOP]
        weights = [6, 5, 3, 3, 3, 3, 5, 4, 4, 10, 9, 7, 3, 1, 6, 2]
        op = rng.choices(ops, weights)[0]
        if op in ALU_OPS or op == Op.MUL:
            a = self.src()
            use_imm = rng.random() < 0.45
            b = R() if use_imm else self.src()
            if a is None or b is None:
                return self.random_nop()
            rd = self.dst(op, (a,) if use_imm else (a, b))
            if rd is None:
                return self.random_nop()
            sh = (rng.choice(MUL_SHIFTS) if rng.random() < 0.5 else rng.randrange(64))
            return Insn(op, rd, a, b, sh, use_imm, B(), rand_imm(rng))
        if op == Op.CMOV:
            a, c = self.src(), self.src(prefer_flag=True)
            rd = None if a is None or c is None else self.dst(op, (a, c))
            if rd is None:
                return self.random_nop()
            return Insn(op, rd, a, c, rng.randrange(64), B(), B(), rand_imm(rng))
        if op in (Op.LD, Op.ST):
            addr = self.address(store=op == Op.ST)
            if addr is None or not self.can_read(addr[0]):
                return self.random_nop()
            base, imm = addr
            if op == Op.LD:
                rd = self.dst(op, (base,))
                if rd is None:
                    return self.random_nop()
                return Insn(op, rd, base, R(), rng.randrange(64), B(), B(), imm)
            v = self.src()
            if v is None:
                return self.random_nop()
            return Insn(op, R(), base, v, rng.randrange(64), B(), B(), imm)
        if op == Op.IN:
            rd = self.dst(op)
            if rd is None:
                return self.random_nop()
            return Insn(op, rd, R(), R(), rng.randrange(64), B(), B(),
                        rng.randrange(len(isa.IN_PORTS)))
        if op == Op.OUT:
            v = self.src()
            if v is None:
                return self.random_nop()
            return Insn(op, R(), R(), v, rng.randrange(64), B(), B(), 0)
        if op == Op.PRED:
            return self.random_pred()
        return self.random_nop()

    def random_pred(self) -> Insn:
        rng = self.rng
        R = lambda: rng.randrange(32)  # noqa: E731
        if rng.random() < 0.08 and self.can_read(P_ROM) and P_ROM in self.ptr:
            # never taken (a ROM pointer is non-zero): any imm, the extremes included
            return Insn(Op.PRED, R(), R(), P_ROM, R() * 2, bool(R() & 1), bool(R() & 2),
                        rng.choice((IMM_MIN, IMM_MAX, -1, rand_imm(rng))))
        c = self.src(prefer_flag=True)
        if c is None:
            return self.random_nop()
        room = 12 if self.loop is None else self.loop["L"] - 1 - self.loop["pos"]
        n = min(room, rng.choice((0, 1, 1, 2, 3, 4, 5, 8, 12)))
        return Insn(Op.PRED, R(), R(), c, rng.randrange(64), bool(R() & 1), bool(R() & 2), n)

    def nullified_halt(self) -> None:
        """PRED r0 (always taken, live: no region open) over a few slots holding a HALT."""
        rng = self.rng
        room = 6 if self.loop is None else self.loop["L"] - 1 - self.loop["pos"]
        if room < 1 or self.in_region():
            return
        n = rng.randint(1, room)
        self.emit(Insn(Op.PRED, rng.randrange(32), rng.randrange(32), 0, rng.randrange(64),
                       False, False, n))
        at = rng.randrange(n)
        for k in range(n):
            if k == at:
                self.emit(Insn(Op.HALT, rng.randrange(32), rng.randrange(32), rng.randrange(32),
                               rng.randrange(64), True, True, rand_imm(rng)))
            else:
                self.emit(self.random_insn())

    def loop_insn(self, L: int, C: int, step: int) -> Insn:
        rng = self.rng
        return Insn(Op.LOOP, L & 31, (L >> 5) & 31, L >> 10, step, bool(rng.getrandbits(1)),
                    bool(rng.getrandbits(1)), C)

    def begin_loop(self, L: int, C: int, step: int) -> None:
        assert self.loop is None and not self.in_region() and L >= 2 and C >= 1
        self.emit(self.loop_insn(L, C, step))
        self.loop = {"s0": self.slot, "L": L, "C": C, "step": step, "pos": 0, "minread": {},
                     "lastwrite": {}}

    def random_loop(self) -> None:
        rng = self.rng
        L = rng.choice((2, 2, 3, 4, 5, 6, 8, 11, 16))
        C = rng.choice((1, 1, 2, 3, 4, 5, 7, 12, 30))
        step = rng.choice((0, 1, 1, 2, 3, 17, 63))
        self.leave_regions()
        self.begin_loop(L, C, step)
        while self.loop is not None:
            if rng.random() < 0.04:
                self.nullified_halt()
                continue
            self.emit(self.random_insn())

    def random_section(self, n: int) -> None:
        rng = self.rng
        for _ in range(n):
            r = rng.random()
            if r < 0.06 * self.loop_weight:
                self.random_loop()
            elif r < 0.06 * self.loop_weight + 0.015:
                self.nullified_halt()
            else:
                self.emit(self.random_insn())

    # -- run frames ------------------------------------------------------------------------------
    def set_pointers(self) -> None:
        rng = self.rng
        self.ptr[P_ROM] = isa.ROM_BASE + rng.randrange(isa.ROM_DEPTH)
        self.ptr[P_RAM] = rng.randrange(isa.RAM_DEPTH)
        self.ptr[P_FAR] = self.far
        self.put(Insn(Op.LD, P_FAR, 0, 0, 0, False, False, isa.ROM_BASE))   # ROM word 0
        self.put(Insn(Op.ADD, P_ROM, 0, 0, 0, True, False, self.ptr[P_ROM]))
        self.put(Insn(Op.ADD, P_RAM, 0, 0, 0, True, False, self.ptr[P_RAM]))

    def clear_machine(self) -> None:
        """Zero the RAM (a LOOP of 1024 x 2 stores on r31) and set every register: the state
        after any reset then equals a fresh Machine's (memories are not reset)."""
        self.begin_loop(2, isa.RAM_DEPTH // 2, 2)
        self.emit(Insn(Op.ST, 0, isa.R_INDEX, 0, 0, False, False, 0))
        self.emit(Insn(Op.ST, 0, isa.R_INDEX, 0, 0, False, False, 1))
        for r in range(1, isa.R_INDEX):
            if self.rng.random() < 0.5:
                self.put(Insn(Op.ADD, r, 0, 0, 0, True, False, rand_imm(self.rng)))
            else:
                self.put(Insn(Op.LD, r, 0, 0, 0, False, False,
                              isa.ROM_BASE + self.rng.randrange(len(self.rom))))

    def finish_run(self, *, out: bool | None = None, tail: int | None = None) -> None:
        """Store r1-r30 (then maybe OUT), write the carry registers, maybe a PRED region on the
        register ``tail`` (random if None) over the two slots before the HALT, HALT."""
        rng = self.rng
        self.leave_regions()
        regs = list(range(1, isa.R_INDEX))
        rng.shuffle(regs)
        while regs:
            ok = [r for r in regs if self.can_read(r)]
            if not ok:
                self.nop()
                continue
            r = ok[0]
            regs.remove(r)
            self.emit(Insn(Op.ST, rng.randrange(32), 0, r, rng.randrange(64), True, True,
                           DUMP_BASE + r))
        if out or (out is None and rng.random() < 0.5):
            self.put(Insn(Op.OUT, 0, 0, self.src(), 0, False, False, 0))
        for r in CARRY_REGS:
            op = rng.choice((Op.ADD, Op.MUL, Op.LD, Op.IN, Op.SUB))
            if op == Op.LD:
                i = Insn(op, r, 0, 0, 0, False, False,
                         isa.ROM_BASE + rng.randrange(len(self.rom)))
            elif op == Op.IN:
                i = Insn(op, r, 0, 0, 0, False, False, rng.randrange(len(isa.IN_PORTS)))
            else:
                i = Insn(op, r, rng.randint(5, N_DATA), 0, rng.randrange(64), True,
                         bool(rng.getrandbits(1)), rand_imm(rng))
            self.put(i)
        if tail is None and rng.random() < 0.5:
            tail = self.src(prefer_flag=True)
        if tail is not None:
            self.put(Insn(Op.PRED, 0, 0, tail, 0, False, False, 2))
            self.emit(Insn(Op.ST, 0, 0, self.src(), 0, False, False, CARRY_BASE + 8))
            self.emit(Insn(Op.OUT, 0, 0, self.src(), 0, False, False, 0))
        self.emit(Insn(Op.HALT, rng.randrange(32), rng.randrange(32), rng.randrange(32),
                       rng.randrange(64), bool(rng.getrandbits(1)), bool(rng.getrandbits(1)),
                       rand_imm(rng)))

    def tick_prologue(self) -> None:
        """Read the previous run's last writes in the first slots (legal: a run starts with
        every register ready), then the pointers and some frame inputs."""
        for k, r in enumerate(CARRY_REGS):
            self.emit(Insn(Op.ST, 0, 0, r, 0, False, False, CARRY_BASE + k))
        self.set_pointers()
        for r in (5, 6, 7):
            self.put(Insn(Op.IN, r, 0, 0, 0, False, False, self.rng.randrange(5)))


def random_case(seed: int, n_init: int, n_tick: int, loop_weight: float) -> dict:
    rng = random.Random(seed)
    far = rng.choice((-1, 1)) * rng.randint(1 << 14, IMM_MAX - isa.ROM_BASE - isa.ROM_DEPTH)
    rom = rom_table(rng, far=far)
    g = ProgramGen(rng, rom, loop_weight)
    g.start_run()
    g.clear_machine()
    g.set_pointers()
    g.random_section(n_init)
    g.finish_run()
    entry = g.start_run()
    g.tick_prologue()
    g.random_section(n_tick)
    g.finish_run()
    return {"program": [i.encode() for i in g.code], "rom": rom, "tick_entry": entry}


def directed_case(seed: int) -> dict:
    """MUL on table pairs picked by the frame (d_left, d_right = ROM indices), all shifts; PRED
    boundaries, small loops, r0 writes."""
    rng = random.Random(seed)
    table = extremes()
    rom = [0] + table + [0] * 3
    g = ProgramGen(rng, rom)
    g.start_run()
    g.clear_machine()
    g.set_pointers()
    # r0 ignores writes from every writing op
    for op in (Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ, Op.MUL):
        g.put(Insn(op, 0, 8, 0, 3, True, True, 77))
    g.put(Insn(Op.CMOV, 0, 8, 9, 0, False, False, 0))
    g.put(Insn(Op.LD, 0, 0, 0, 0, False, False, isa.ROM_BASE + 7))
    g.put(Insn(Op.IN, 0, 0, 0, 0, False, False, 4))
    for k in range(6):
        g.put(Insn(Op.ST, 0, 0, 0, 0, False, False, 100 + k))
    directed_snippets(g)
    g.finish_run(out=False, tail=20)

    entry = g.start_run()
    g.tick_prologue()
    # the operands: ROM[d_left], ROM[d_right] (data-dependent load addresses; the frame's
    # d_left and d_right stay below ROM_DEPTH)
    g.put(Insn(Op.IN, 10, 0, 0, 0, False, False, 0))
    g.put(Insn(Op.IN, 11, 0, 0, 0, False, False, 2))
    g.put(Insn(Op.LD, 12, 10, 0, 0, False, False, isa.ROM_BASE))
    g.put(Insn(Op.LD, 13, 11, 0, 0, False, False, isa.ROM_BASE))
    products = [(sh, rnd, None) for sh in range(64) for rnd in (False, True)]
    products += [(sh, rnd, imm) for imm in (IMM_MIN, IMM_MAX, -1, 1, 0, 12345)
                 for sh, rnd in ((0, False), (19, True), (47, True), (63, False))]
    for k in range(0, len(products), 8):          # 8 products, then their 8 stores
        group = products[k:k + 8]
        for n, (sh, rnd, imm) in enumerate(group):
            g.put(Insn(Op.MUL, 14 + n, 12, 0 if imm is not None else 13, sh, imm is not None,
                       rnd, imm or 0))
        for n in range(len(group)):
            g.put(Insn(Op.ST, 0, 0, 14 + n, 0, False, False, PRODUCTS + k + n))
    # every ALU op and CMOV on the pair, both ways round (the signed compares' 49th bit)
    alu = [(op, a, b) for op in ALU_OPS + (Op.CMOV,) for a, b in ((12, 13), (13, 12))]
    for k in range(0, len(alu), 8):
        group = alu[k:k + 8]
        for n, (op, a, b) in enumerate(group):
            g.put(Insn(op, 14 + n, a, b, 0, False, False, 0))
        for n in range(len(group)):
            g.put(Insn(Op.ST, 0, 0, 14 + n, 0, False, False, ALU_RESULTS + k + n))
    directed_snippets(g, tick=True)
    g.finish_run(out=False, tail=20)
    return {"program": [i.encode() for i in g.code], "rom": rom, "tick_entry": entry,
            "n_table": len(table), "n_products": len(products), "n_alu": len(alu)}


def directed_snippets(g: ProgramGen, tick: bool = False) -> None:
    """PRED at region boundaries, LOOPs of count 1 / body 2, back to back; results stored at
    RAM 1000 + k (1500 + k in the tick)."""
    base = 1500 if tick else 1000
    n = [0]

    def store(r):
        g.put(Insn(Op.ST, 0, 0, r, 0, False, False, base + n[0]))
        n[0] += 1

    def setv(r, v):
        g.put(Insn(Op.ADD, r, 0, 0, 0, True, False, v))

    cond_t, cond_f = 20, 21         # 0 (in a tick: the frame's follow) and 5

    def set_conditions():
        g.put(Insn(Op.IN, cond_t, 0, 0, 0, False, False, 4) if tick else
              Insn(Op.ADD, cond_t, 0, 0, 0, True, False, 0))
        setv(cond_f, 5)

    set_conditions()
    for r in range(22, 28):
        setv(r, 0)
    g.leave_regions()
    for c in (cond_t, cond_f, 0):
        # region of length 1 then a write right after it; length 0 (no region)
        g.put(Insn(Op.PRED, 0, 0, c, 0, False, False, 1))
        g.emit(Insn(Op.ADD, 22, 22, 0, 0, True, False, 1))
        g.emit(Insn(Op.ADD, 23, 23, 0, 0, True, False, 1))
        g.emit(Insn(Op.PRED, 0, 0, c, 0, False, False, 0))
        g.emit(Insn(Op.ADD, 24, 24, 0, 0, True, False, 1))
        # nested: an outer region of 6 holding a PRED whose region runs 3 past it
        g.emit(Insn(Op.PRED, 0, 0, c, 0, False, False, 6))
        g.emit(Insn(Op.ST, 0, 0, cond_f, 0, False, False, base + 90))
        g.emit(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 7))
        for k in range(9):
            r = 22 + k % 6
            g.emit(Insn(Op.ADD, r, r, 0, 0, True, False, 1 << k) if k % 4 != 3 else
                   Insn(Op.OUT, 0, 0, cond_f if k < 6 else 0, 0, False, False, 0))
        g.leave_regions()
        for r in (22, 23, 24, 25, 26, 27):
            store(r)
    # LOOP count 1, body 2; a PRED region ending exactly at the body's end; back-to-back loops
    for C, L, step in ((1, 2, 5), (1, 7, 1), (3, 2, 1), (4, 5, 63), (2, 4, 0), (3, 3, 2)):
        g.begin_loop(L, C, step)
        g.emit(Insn(Op.ST, 0, isa.R_INDEX, isa.R_INDEX, 0, False, False, base + 100 + n[0]))
        if L >= 5:
            # a region from the body's second slot to its end, taken in iteration 0 only
            g.emit(Insn(Op.PRED, 0, 0, isa.R_INDEX, 0, False, False, L - 2))
            for k in range(L - 3):
                g.emit(Insn(Op.ADD, 22 + k, 22 + k, isa.R_INDEX, 0, False, False, 0))
            g.emit(Insn(Op.ST, 0, isa.R_INDEX, 26, 0, False, False, base + 300 + n[0]))
        elif L == 4:
            # loop-carried: r27, r26 read and written in the last slots (distance 4)
            g.emit(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 1))
            g.emit(Insn(Op.ADD, 27, 27, 0, 0, True, False, 3))
            g.emit(Insn(Op.ADD, 26, 26, isa.R_INDEX, 0, False, False, 0))
        elif L == 3:
            g.emit(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 1))
            g.emit(Insn(Op.ADD, 27, 0, isa.R_INDEX, 0, False, False, 0))
        else:
            g.emit(Insn(Op.ADD, 26, isa.R_INDEX, 0, 0, True, False, 1))
        n[0] += 8
    for r in range(22, 28):
        store(r)
    # a region ending at the last slot before a LOOP (one ending just before the run's HALT: in
    # finish_run)
    g.put(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 2))
    g.emit(Insn(Op.ADD, 22, 0, 0, 0, True, False, 9))
    g.emit(Insn(Op.ST, 0, 0, cond_f, 0, False, False, base + 91))
    g.begin_loop(2, 2, 1)
    g.emit(Insn(Op.ST, 0, isa.R_INDEX, cond_f, 0, False, False, base + 92))
    g.emit(Insn(Op.NOP))
    store(22)
    # a long region (the kill counter's upper bits) of random instructions
    g.put(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 90 if tick else 600))
    for _ in range(90 if tick else 600):
        g.emit(g.random_insn())
    g.leave_regions()
    set_conditions()
    g.nullified_halt()
    # HALT in a region: nullified if cond_t is 0 (always in init; in a tick follow = 0), else
    # the run ends here (its slot count depends on the frame)
    g.put(Insn(Op.PRED, 0, 0, cond_t, 0, False, False, 3))
    g.emit(Insn(Op.HALT))
    g.emit(Insn(Op.NOP))
    g.emit(Insn(Op.NOP))


# ---- simulation side -----------------------------------------------------------------------------

def load_case() -> dict:
    return json.loads(Path(os.environ[CASE_ENV]).read_text())


class Harness:
    def __init__(self, dut, case: dict):
        self.dut = dut
        self.tb = Tb(dut)
        self.case = case
        self.machine = Machine(case["program"], case["rom"])
        self.entry = case["tick_entry"]
        self.bad = 0
        self.noise = random.Random(len(case["program"]))
        self.runs = 0
        self.slots = 0

    def error(self, msg: str) -> None:
        self.bad += 1
        if self.bad <= 12:
            self.dut._log.error(msg)

    async def start(self) -> None:
        tb = self.tb
        tb.set("tick", 0)
        tb.set("rb_addr", 0)
        for n in FRAME_WIDTHS:
            tb.set(n, 0)
        await tb.start()

    async def expect_done(self, k: int, what: str) -> None:
        """Now mid-cycle 0: busy high in cycles 1 .. k-1, done (busy low) in cycle k."""
        from cocotb.triggers import ClockCycles, FallingEdge
        clk = self.dut.clk
        await ClockCycles(clk, k - 1)
        await FallingEdge(clk)                          # cycle k - 1
        early = not self.tb.get("busy") or self.tb.get("done")
        await FallingEdge(clk)                          # cycle k
        if early or not self.tb.get("done") or self.tb.get("busy"):
            got = None
            for extra in range(200):
                if self.tb.get("done"):
                    got = k + extra
                    break
                await FallingEdge(clk)
            self.error(f"{what}: done expected {k} cycles after the request, "
                       f"{'earlier' if early else got}")
            while self.tb.get("busy"):
                await FallingEdge(clk)

    async def init(self) -> int:
        """Reset, then the init run: done in cycle slots + DONE_DELAY - 1."""
        await self.start()
        s = self.machine.run(0, MAX_TICK_SLOTS)
        await self.expect_done(s + SequencerCore.DONE_DELAY - 1, "init run")
        self.check_motor("init")
        self.runs += 1
        return s

    async def tick(self, frame: dict[str, int]) -> int:
        """Request a tick now (mid-cycle c), return when done (mid-cycle c + slots + 3)."""
        from cocotb.triggers import FallingEdge
        for name, v in frame.items():
            self.tb.set(name, v)
        self.tb.set("tick", 1)
        self.machine.ports.update(frame)
        s = self.machine.run(self.entry, MAX_TICK_SLOTS)
        self.slots += s
        await FallingEdge(self.dut.clk)
        self.tb.set("tick", 0)
        for name, w in FRAME_WIDTHS.items():      # IN reads the frame latched at the request
            self.tb.set(name, self.noise.getrandbits(w))
        await self.expect_done(s + SequencerCore.DONE_DELAY - 1, f"tick {self.runs}")
        self.check_motor(f"tick {self.runs}")
        self.runs += 1
        return s

    async def idle(self, n: int, what: str) -> None:
        """n cycles without busy or done (nothing started)."""
        from cocotb.triggers import FallingEdge
        for _ in range(n):
            await FallingEdge(self.dut.clk)
            if self.tb.get("busy") or self.tb.get("done"):
                self.error(f"{what}: a run started without a request")
                return

    def check_motor(self, what: str) -> None:
        want = self.machine.out["motor"] & 7
        if self.tb.get("motor") != want:
            self.error(f"{what}: motor {self.tb.get('motor')}, Machine {want}")

    async def readback(self, addrs) -> list[int]:
        from cocotb.triggers import FallingEdge
        got = []
        addrs = list(addrs)
        lat = SequencerCore.RB_LATENCY
        for k in range(len(addrs) + lat):
            if k < len(addrs):
                self.tb.set("rb_addr", addrs[k])
            await FallingEdge(self.dut.clk)
            if k + 1 >= lat and len(got) < len(addrs):
                got.append(self.tb.get("rb_data"))
        return got

    async def compare(self, addrs, what: str) -> None:
        addrs = list(addrs)
        got = await self.readback(addrs)
        n = 0
        for a, g in zip(addrs, got):
            want = self.machine.load(a) & isa.MASK
            if g != want:
                n += 1
                if n <= 4:
                    self.error(f"{what}: M[{a}] rtl {g:#x} Machine {want:#x}")
        if n > 4:
            self.error(f"{what}: {n} words differ")

    async def compare_ram(self, what: str) -> None:
        await self.compare(range(isa.RAM_DEPTH), what)


def random_frame(rng: random.Random) -> dict[str, int]:
    frame = {}
    for name, w in FRAME_WIDTHS.items():
        frame[name] = rng.choice((0, (1 << w) - 1, rng.randrange(1 << w)))
    return frame


@cocotb.test()
async def random_program(dut):
    from cocotb.triggers import FallingEdge
    case = load_case()
    h = Harness(dut, case)
    rng = random.Random(stimulus_seed() * 7919 + case["seed"])
    init_slots = await h.init()
    await h.compare_ram("after init")
    back_to_back = 0
    for t in range(case["ticks"]):
        await h.tick(random_frame(rng))
        if rng.random() < 0.4 and t + 1 < case["ticks"]:
            back_to_back += 1          # the next request in the done cycle
            continue
        for _ in range(rng.randrange(4)):
            await FallingEdge(dut.clk)
        await h.compare_ram(f"after tick {h.runs - 1}")
    dut._log.info(f"{len(case['program'])} instructions, init {init_slots} slots, "
                  f"{case['ticks']} ticks of {h.slots / case['ticks']:.0f} slots on average "
                  f"({back_to_back} requested in the done cycle), {h.bad} mismatches")
    assert h.bad == 0


@cocotb.test()
async def directed_program(dut):
    from cocotb.triggers import FallingEdge
    case = load_case()
    h = Harness(dut, case)
    rng = random.Random(stimulus_seed())
    await h.init()
    await h.compare_ram("after init")
    n = case["n_table"]
    pairs = [(i, j) for i in range(1, n + 1) for j in range(1, n + 1)]
    pairs += [(n + 1, 3), (2, n + 3), (isa.ROM_DEPTH - 1, 5)]     # past the table: ROM reads 0
    for k, (i, j) in enumerate(pairs):
        frame = random_frame(rng)
        frame.update(d_left=i, d_right=j, follow=k & 1)
        await h.tick(frame)
        if k % 3 != 2:
            await h.compare(range(1500, 1500 + 100), f"pair {i},{j}")
            await h.compare(range(PRODUCTS, PRODUCTS + case["n_products"]), f"pair {i},{j}")
            await h.compare(range(ALU_RESULTS, ALU_RESULTS + case["n_alu"]), f"pair {i},{j}")
        if k % 50 == 0:
            await h.compare_ram(f"after pair {k}")
        await FallingEdge(dut.clk)
    await h.compare_ram("at the end")
    dut._log.info(f"{len(pairs)} operand pairs x ({case['n_products']} products, "
                  f"{case['n_alu']} ALU results), {h.bad} mismatches")
    assert h.bad == 0


@cocotb.test()
async def overrun_and_rom(dut):
    """The init run's timing and the whole ROM region through the readback port (zeros past the
    table); a tick requested during a tick, then after a reset one during the init run: each
    sets overrun (sticky until reset) and is ignored."""
    from cocotb.triggers import FallingEdge
    case = load_case()
    h = Harness(dut, case)
    await h.init()
    if h.tb.get("overrun"):
        h.error("overrun set without a request while busy")
    await h.compare(range(isa.ROM_BASE, isa.ROM_BASE + isa.ROM_DEPTH), "ROM region")
    await h.compare_ram("after init")
    # a tick, and a second request two cycles into it
    frame = {name: 1 for name in FRAME_WIDTHS}
    h.tb.drive(frame)
    h.machine.ports.update(frame)
    h.tb.set("tick", 1)
    s = h.machine.run(h.entry, MAX_TICK_SLOTS)
    await FallingEdge(dut.clk)
    h.tb.set("tick", 0)
    await FallingEdge(dut.clk)
    h.tb.set("tick", 1)
    await FallingEdge(dut.clk)
    h.tb.set("tick", 0)
    if not h.tb.get("overrun"):
        h.error("a tick during a tick did not set overrun")
    await h.expect_done(s + SequencerCore.DONE_DELAY - 3, "tick with an overrun")
    await h.idle(s + 20, "after the tick with an overrun")
    await h.compare_ram("after the tick")
    # reset: overrun clears; a request during the init run
    h.machine = Machine(case["program"], case["rom"])
    dut.rst.value = 1
    await FallingEdge(dut.clk)
    await FallingEdge(dut.clk)
    dut.rst.value = 0
    s = h.machine.run(0, MAX_TICK_SLOTS)
    if h.tb.get("overrun") or not h.tb.get("busy"):
        h.error("after reset: overrun set or not busy")
    for _ in range(5):
        await FallingEdge(dut.clk)
    h.tb.set("tick", 1)                 # cycle 5: ignored
    await FallingEdge(dut.clk)
    h.tb.set("tick", 0)
    if not h.tb.get("overrun"):
        h.error("a tick during the init run did not set overrun")
    await h.expect_done(s + SequencerCore.DONE_DELAY - 1 - 6, "init run with an overrun")
    await h.idle(s + 20, "after the init run with an overrun")
    await h.compare_ram("after the second init run")
    assert h.bad == 0


# ---- build side ----------------------------------------------------------------------------------

def build_seed() -> int:
    """The stimulus seed on the pytest side (SEED, as `run_cocotb` passes it to the simulation
    as the `stimulus_seed`)."""
    return int(os.environ.get("SEED", "1"))


def validate(case: dict, ticks: int = 3) -> None:
    """Machine runs the program (init and a few ticks): it raises on any contract violation."""
    rng = random.Random(1)
    m = Machine(case["program"], case["rom"])
    m.run(0, MAX_TICK_SLOTS)
    for _ in range(ticks):
        frame = random_frame(rng)
        if "n_table" in case:
            frame.update(d_left=frame["d_left"] % isa.ROM_DEPTH,
                         d_right=frame["d_right"] % isa.ROM_DEPTH)
        m.ports.update(frame)
        m.run(case["tick_entry"], MAX_TICK_SLOTS)


def run_case(name: str, case: dict, testcase: str) -> None:
    validate(case)
    build_dir = BUILD_ROOT / name
    build_dir.mkdir(parents=True, exist_ok=True)
    path = build_dir / "case.json"
    path.write_text(json.dumps(case))
    core = SequencerCore(program=case["program"], rom=case["rom"],
                         tick_entry=case["tick_entry"])
    run_cocotb(core, name=name, test_module="cocotb_tests.test_seq_core", testcase=testcase,
               min_tests=len(testcase.split(",")), extra_env={CASE_ENV: str(path)})


@pytest.mark.parametrize("name", sorted(RANDOM_CASES))
def test_seq_core_random(name):
    offset, n_init, n_tick, ticks, loop_weight = RANDOM_CASES[name]
    seed = build_seed() * 1000 + offset
    case = random_case(seed, n_init, n_tick, loop_weight)
    case.update(seed=seed, ticks=ticks)
    run_case(name, case, "random_program")


def test_seq_core_directed():
    run_case("seq_core_directed", directed_case(build_seed()),
             "directed_program,overrun_and_rom")


def test_seq_core_generator_is_legal():
    """Many generated programs pass Machine (the generator's legality by construction)."""
    for seed in range(12):
        validate(random_case(seed, 80, 200, 1.0 + seed % 3), ticks=2)


def test_seq_core_parameters():
    halt = Insn(Op.HALT).encode()
    with pytest.raises(ValueError, match="at least one"):
        SequencerCore(program=[], tick_entry=0)
    with pytest.raises(ValueError, match=r"program\[1\].*op 31"):
        SequencerCore(program=[halt, 31], tick_entry=0)
    with pytest.raises(ValueError, match=r"program\[0\].*-1"):
        SequencerCore(program=[-1], tick_entry=0)
    with pytest.raises(ValueError, match="tick_entry.*5"):
        SequencerCore(program=[halt], tick_entry=5)
    with pytest.raises(ValueError, match="ROM_DEPTH"):
        SequencerCore(program=[halt], rom=[0] * (isa.ROM_DEPTH + 1), tick_entry=0)
    with pytest.raises(ValueError, match=r"rom\[1\]"):
        SequencerCore(program=[halt], rom=[0, 1 << 48], tick_entry=0)
    with pytest.raises(ValueError, match="'sram'"):
        SequencerCore(program=[halt], tick_entry=0, ram="sram")
    with pytest.raises(TypeError, match="program"):
        SequencerCore(program="halt", tick_entry=0)
    core = SequencerCore(program=[halt, halt], rom=[-1], tick_entry=1, ram="ice40")
    assert core.rom == (isa.MASK,) and core.tick_entry == 1 and core.ram == "ice40"
    assert core.program == (halt, halt)
    # the variants Verilator does not build elaborate: no ROM, the iCE40 SPRAMs
    from amaranth.back import rtlil
    assert "SB_SPRAM256KA" in rtlil.convert(core, name="top")
    rtlil.convert(SequencerCore(program=[halt], tick_entry=0), name="top")
