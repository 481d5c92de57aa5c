"""The sequencer's assembler: programs written as Python calls, scheduled to the timing contract.

A `Builder` collects instructions on named registers (`Reg`; plain ints are immediates), hardware
loops (`with b.loop(count, step):`) and predicated regions (`with b.when(cond):`), then
`assemble()` turns them into instruction words:

* each straight-line run of instructions is list-scheduled: an instruction issues in the first
  slot where its operands are ready (`isa.LATENCY` after their producers) and every earlier
  instruction it depends on has issued (register write-after-read and write-after-write, memory
  accesses that may alias, ports), taking them in program order otherwise; empty slots are NOPs;
* a loop body is padded so that values carried from one iteration to the next are ready;
* a predicated region's PRED counts the region's slots.

So a program is written for clarity; the schedule, the NOPs and the slot count follow from it.
Memory accesses name a region of the layout (`Region`); two accesses may alias unless they are in
different regions, or in one region at different offsets from the same base register among r0
and r31 (the loop index).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

from . import isa
from .isa import Insn, Op

__all__ = ["Reg", "Region", "Builder", "Program", "ZERO", "INDEX"]


@dataclass(frozen=True)
class Reg:
    n: int
    name: str = ""

    def __repr__(self):
        return f"r{self.n}" + (f"({self.name})" if self.name else "")


ZERO = Reg(0, "zero")
INDEX = Reg(isa.R_INDEX, "index")


@dataclass(frozen=True)
class Region:
    """A named range of data memory: RAM (base < RAM_DEPTH) or ROM."""
    name: str
    base: int
    depth: int

    def __post_init__(self):
        ram = 0 <= self.base and self.base + self.depth <= isa.RAM_DEPTH
        rom = isa.ROM_BASE <= self.base and self.base + self.depth <= isa.ROM_BASE + isa.ROM_DEPTH
        if self.depth < 1 or not (ram or rom):
            raise ValueError(f"region {self.name!r} at {self.base} (depth {self.depth}) lies "
                             f"outside RAM and ROM")

    @property
    def rom(self) -> bool:
        return self.base >= isa.ROM_BASE


@dataclass
class _Op:
    insn: Insn
    mem: tuple | None = None      # (region name, base register, offset) of LD / ST
    port: bool = False            # IN / OUT


@dataclass
class _Loop:
    count: int
    step: int
    body: list = field(default_factory=list)


@dataclass
class _When:
    cond: Reg
    body: list = field(default_factory=list)


@dataclass(frozen=True)
class Program:
    """Assembled code: instruction words, the entry addresses by name, and the slots each entry
    takes to its HALT (loops expanded; the run time of a tick in slots)."""
    words: tuple[int, ...]
    entries: dict
    slots: dict
    marks: dict = field(default_factory=dict)
    loops: tuple = ()

    def profile(self) -> list[tuple[str, int, int]]:
        """(mark, words, slots) from each mark to the next (or the next HALT)."""
        names = sorted(self.marks, key=self.marks.get)
        ends = [self.marks[n] for n in names[1:]] + [len(self.words)]
        out = []
        for name, end in zip(names, ends):
            lo = self.marks[name]
            halt = next((k + 1 for k in range(lo, end)
                         if Insn.decode(self.words[k]).op == Op.HALT), end)
            out.append((name, halt - lo, halt - lo + sum(
                (c - 1) * b for s, b, c in self.loops if lo <= s < halt)))
        return out


def _b(b):
    """(rb, use_imm, imm) of a B operand: a Reg or an int immediate."""
    if isinstance(b, Reg):
        return b.n, False, 0
    if isinstance(b, bool) or not isinstance(b, int):
        raise TypeError(f"operand must be a Reg or an int immediate, not {b!r}")
    return 0, True, b


class Builder:
    """Collects a program; see the module docstring."""

    def __init__(self):
        self._top: list = []
        self._stack = [self._top]
        self._free = list(range(1, isa.R_INDEX))
        self._in_loop = False
        self._when_depth = 0

    # -- registers -----------------------------------------------------------------------------
    def reg(self, name: str = "") -> Reg:
        if not self._free:
            raise RuntimeError("the sequencer has no free register left")
        return Reg(self._free.pop(0), name)

    def regs(self, *names: str) -> tuple[Reg, ...]:
        return tuple(self.reg(n) for n in names)

    def free(self, *regs: Reg) -> None:
        for r in regs:
            if r.n in self._free or r.n in (0, isa.R_INDEX):
                raise RuntimeError(f"register {r!r} freed twice or not allocatable")
            self._free.insert(0, r.n)

    # -- structure -----------------------------------------------------------------------------
    def entry(self, name: str) -> None:
        """Mark where an entry starts (at the top level, after a HALT)."""
        if len(self._stack) != 1:
            raise RuntimeError("an entry must be at the top level")
        self._top.append(("entry", name))

    def mark(self, name: str) -> None:
        """Name this point of the program (`Program.marks`: its address; for profiles)."""
        if len(self._stack) != 1:
            raise RuntimeError("a mark must be at the top level")
        self._top.append(("mark", name))

    @contextlib.contextmanager
    def loop(self, count: int, step: int = 1):
        """The body runs ``count`` times; INDEX reads iteration * step in it."""
        if self._in_loop:
            raise RuntimeError("sequencer loops do not nest")
        if not (isinstance(count, int) and count >= 1 and isinstance(step, int)
                and 0 <= step < 64):
            raise ValueError(f"loop count must be >= 1 and step 0-63, not {count!r}, {step!r}")
        if self._when_depth:
            raise RuntimeError("a loop cannot sit in a predicated region")
        lp = _Loop(count, step)
        self._stack[-1].append(lp)
        self._stack.append(lp.body)
        self._in_loop = True
        try:
            yield
        finally:
            self._stack.pop()
            self._in_loop = False

    @contextlib.contextmanager
    def when(self, cond: Reg):
        """The body takes effect only if ``cond`` != 0 (its slots are spent either way)."""
        w = _When(cond)
        self._stack[-1].append(w)
        self._stack.append(w.body)
        self._when_depth += 1
        try:
            yield
        finally:
            self._stack.pop()
            self._when_depth -= 1

    def _emit(self, insn: Insn, mem=None, port=False) -> None:
        if insn.op == Op.HALT and (len(self._stack) != 1):
            raise RuntimeError("HALT must be at the top level")
        self._stack[-1].append(_Op(insn, mem, port))

    # -- instructions --------------------------------------------------------------------------
    def _alu(self, op: Op, rd: Reg, a: Reg, b, sh: int = 0, rnd: bool = False) -> Reg:
        rb, use_imm, imm = _b(b)
        self._emit(Insn(op, rd.n, a.n, rb, sh, use_imm, rnd, imm))
        return rd

    def add(self, rd, a, b):
        return self._alu(Op.ADD, rd, a, b)

    def sub(self, rd, a, b):
        return self._alu(Op.SUB, rd, a, b)

    def and_(self, rd, a, b):
        return self._alu(Op.AND, rd, a, b)

    def or_(self, rd, a, b):
        return self._alu(Op.OR, rd, a, b)

    def min(self, rd, a, b):
        return self._alu(Op.MIN, rd, a, b)

    def max(self, rd, a, b):
        return self._alu(Op.MAX, rd, a, b)

    def slt(self, rd, a, b):
        return self._alu(Op.SLT, rd, a, b)

    def seq(self, rd, a, b):
        return self._alu(Op.SEQ, rd, a, b)

    def mul(self, rd, a, b, sh: int = 0, rnd: bool = False):
        """rd = (a * b + (rnd ? 2^(sh-1) : 0)) >> sh."""
        return self._alu(Op.MUL, rd, a, b, sh, rnd)

    def mulc(self, rd, a, k, s: int):
        """`model.fixed.mulc(a, k, s)` = (a k + 2^(s-1)) >> s."""
        return self._alu(Op.MUL, rd, a, k, s, True)

    def li(self, rd, value: int):
        """rd = value (an immediate; wider constants come from the ROM, `Layout.const`)."""
        return self._alu(Op.ADD, rd, ZERO, value)

    def mov(self, rd, a):
        return self._alu(Op.ADD, rd, a, 0)

    def cmov(self, rd: Reg, a: Reg, cond: Reg):
        """if cond != 0: rd = a."""
        self._emit(Insn(Op.CMOV, rd.n, a.n, cond.n))
        return rd

    def ld(self, rd: Reg, region: Region, offset: int = 0, base: Reg = ZERO):
        self._emit(Insn(Op.LD, rd.n, base.n, 0, imm=region.base + offset),
                   mem=(region.name, base.n, offset))
        return rd

    def st(self, region: Region, value: Reg, offset: int = 0, base: Reg = ZERO):
        if region.rom:
            raise ValueError(f"store to ROM region {region.name!r}")
        self._emit(Insn(Op.ST, 0, base.n, value.n, imm=region.base + offset),
                   mem=(region.name, base.n, offset))

    def in_(self, rd: Reg, port: str):
        self._emit(Insn(Op.IN, rd.n, imm=isa.IN_PORTS.index(port)), port=True)
        return rd

    def out(self, port: str, value: Reg):
        self._emit(Insn(Op.OUT, 0, 0, value.n, imm=isa.OUT_PORTS.index(port)), port=True)

    def halt(self):
        self._emit(Insn(Op.HALT))

    # -- assembly ------------------------------------------------------------------------------
    def assemble(self) -> Program:
        """Schedule and encode; the entries' slot counts are those of their runs."""
        code = _Code()
        entries: dict[str, int] = {}
        marks: dict[str, int] = {}
        for item in self._top:
            if isinstance(item, tuple) and item[0] == "mark":
                code.flush()
                marks[item[1]] = len(code.words)
            elif isinstance(item, tuple):
                code.flush()
                entries[item[1]] = len(code.words)
                code.ready.clear()
            else:
                code.add(item)
        code.flush()
        slots = {}
        for name, at in entries.items():
            try:
                end = next(k for k in range(at, len(code.words))
                           if code.words[k].op == Op.HALT)
            except StopIteration:
                raise RuntimeError(f"entry {name!r} has no HALT") from None
            slots[name] = code.slots(at, end + 1)
        return Program(tuple(w.encode() for w in code.words), entries, slots, marks,
                       tuple(code.loops))


# ---- lowering ------------------------------------------------------------------------------------
# Positions are instruction addresses. Between two addresses of one straight-line path at least as
# many slots pass as their difference (more if a loop runs between them), so a register written
# at address w may be read from w + LATENCY on; loop bodies are padded for the values they carry.

class _Code:
    def __init__(self):
        self.words: list[Insn] = []
        self.ready: dict[int, int] = {}     # register -> first address it may be read at
        self.loops: list[tuple[int, int, int]] = []   # (body start, body length, count)
        self._run: list[_Op] = []

    def add(self, item) -> None:
        if isinstance(item, _Op):
            self._run.append(item)
            if item.insn.op == Op.HALT:
                self.flush()
        elif isinstance(item, _When):
            self.flush()
            self._pad(self.ready.get(item.cond.n, 0))
            at = len(self.words)
            self.words.append(Insn(Op.NOP))          # the PRED, once its region is known
            for sub in item.body:
                self.add(sub)
            self.flush()
            self.words[at] = Insn(Op.PRED, rb=item.cond.n, imm=len(self.words) - at - 1)
        else:
            self.flush()
            at = len(self.words)
            self.words.append(Insn(Op.NOP))          # the LOOP
            start = at + 1
            for sub in item.body:
                self.add(sub)
            self.flush()
            self._pad(start + isa.MIN_BODY)
            # a value written in the body and read in it before that write comes from the
            # previous iteration: the body's end is padded until it is ready there
            body = self.words[start:]
            first: dict[int, int] = {}
            last: dict[int, int] = {}
            for k, insn in enumerate(body):
                w = insn.writes()
                if w is not None:
                    first.setdefault(w, k)
                    last[w] = k
            need = max((_carried(body[last[r]]) - (len(body) - last[r]) - k
                        for k, insn in enumerate(body) for r in insn.reads()
                        if r in last and k <= first[r]), default=0)
            self._pad(len(self.words) + need)
            length = len(self.words) - start
            self.words[at] = Insn(Op.LOOP, rd=length & 31, ra=(length >> 5) & 31,
                                  rb=length >> 10, sh=item.step, imm=item.count)
            self.loops.append((start, length, item.count))

    def slots(self, lo: int, hi: int) -> int:
        """Slots taken by running addresses lo..hi-1 (loops in them expanded)."""
        return hi - lo + sum((count - 1) * body for start, body, count in self.loops
                             if lo <= start < hi)

    def _pad(self, until: int) -> None:
        while len(self.words) < until:
            self.words.append(Insn(Op.NOP))

    def flush(self) -> None:
        """List-schedule the pending straight-line run."""
        ops, self._run = self._run, []
        issued = [False] * len(ops)
        left = len(ops)
        while left:
            slot = len(self.words)
            pick = None
            for j, op in enumerate(ops):
                if issued[j]:
                    continue
                if all(self.ready.get(r, 0) <= slot for r in op.insn.reads()) and not any(
                        not issued[k] and (_produces(ops[k], op) or _orders(ops[k], op))
                        for k in range(j)):
                    pick = j
                    break
            if pick is None:
                self.words.append(Insn(Op.NOP))
                continue
            op = ops[pick]
            issued[pick] = True
            left -= 1
            self.words.append(op.insn)
            w = op.insn.writes()
            if w is not None:
                at = slot + isa.latency(op.insn.op)
                # a CMOV may leave rd as it was: no earlier than its previous writer
                self.ready[w] = max(at, self.ready.get(w, 0)) if op.insn.op == Op.CMOV else at


def _carried(insn: Insn) -> int:
    """Slots a value written by insn needs before a read (a CMOV: as long as any writer)."""
    return max(isa.LATENCY.values()) if insn.op == Op.CMOV else isa.latency(insn.op)


def _produces(a: _Op, b: _Op) -> bool:
    w = a.insn.writes()
    return w is not None and w in b.insn.reads()


def _orders(a: _Op, b: _Op) -> bool:
    """Whether b (later in program order) must issue after a for a reason other than a's result:
    write-after-read, write-after-write, ports, memory that may alias, HALT last."""
    ia, ib = a.insn, b.insn
    if ib.op == Op.HALT:
        return True
    wb = ib.writes()
    if wb is not None and (wb in ia.reads() or wb == ia.writes()):
        return True
    if a.port and b.port:
        return True
    if a.mem and b.mem and Op.ST in (ia.op, ib.op):
        (ra, ba, oa), (rb, bb, ob) = a.mem, b.mem
        if ra != rb:
            return False
        return not (ba == bb and ba in (0, isa.R_INDEX) and oa != ob)
    return False
