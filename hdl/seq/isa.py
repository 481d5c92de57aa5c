"""The sequencer core's instruction set: encoding, timing contract and reference semantics.

The sequencer (`hdl.seq`) runs the controller's tick as a program, one instruction per cycle,
on one shared datapath: the core for parts too small for the lane pipeline (`hdl.controller`),
such as the iCE40UP5K. This module is its specification; `Machine` is the reference
interpreter that the RTL core (`hdl.seq.core`) is held to, instruction by instruction.

Registers: 32 of WORD = 48 bits, two's complement. r0 reads 0 and ignores writes. r31 is not
a register: it reads the hardware loop's index (`R_INDEX`).

Data memory: word-addressed, WORD bits. Addresses 0..RAM_DEPTH-1 are read-write (the state;
single-port RAM: one access per slot); ROM_BASE..ROM_BASE+ROM_DEPTH-1 are read-only, their
contents part of the program image (the tables). Anything else is refused.

Instruction word (INSN_BITS = 48, LSB first):

    op 5 | rd 5 | ra 5 | rb 5 | sh 6 | use_imm 1 | rnd 1 | imm 20 (signed)

B is imm if use_imm else r[rb]. Every result is wrapped to WORD bits.

    NOP                      nothing
    ADD  rd = a + B          SUB  rd = a - B
    AND  rd = a & B          OR   rd = a | B
    MIN  rd = min(a, B)      MAX  rd = max(a, B)          (signed)
    SLT  rd = (a < B)        SEQ  rd = (a == B)           (signed; 1 or 0)
    CMOV if r[rb] != 0: rd = a
    MUL  rd = (a * b32 + (rnd and sh ? 2^(sh-1) : 0)) >> sh   b32 = B's low 32 bits, signed;
                             the product is exact, the shift arithmetic (floor)
    LD   rd = M[a + imm]     ST   M[a + imm] = r[rb]
    IN   rd = port[imm]      (the frame latched at the tick request, `IN_PORTS`)
    OUT  port[imm] = r[rb]   (`OUT_PORTS`: the motor command)
    PRED if r[rb] == 0: the next imm slots are nullified (no register write, store, OUT)
    LOOP the next `body` slots run imm times; r31 reads iteration * sh in them
         (body = rd | ra << 5 | rb << 10, at least 2; no PRED region, LOOP or HALT crosses the
         end of a body; loops do not nest)
    HALT the program ends (the tick's results are committed)

Timing contract: a register written by the instruction in slot t may be read from slot
t + LATENCY[op] on: 1 for the ALU ops, IN and CMOV, 2 for LD, 3 for MUL (the RTL forwards
results to the next instructions; every result is written back in program order). A CMOV
whose condition is false leaves rd as it was, so its rd is readable no earlier than that of the
instruction that wrote rd before it. Reading earlier is not allowed (the assembler never does,
`Machine` refuses it). PRED's condition obeys the same rule. Memory and ports act in program
order. A slot is one cycle: a run takes `Machine.slots` slots from its entry to its HALT, and
the RTL adds a fixed number of cycles to that (`hdl.seq.core`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

__all__ = ["WORD", "N_REGS", "R_INDEX", "LATENCY", "latency", "INSN_BITS", "IMM_BITS", "RAM_DEPTH",
           "ROM_BASE", "ROM_DEPTH", "ADDR_BITS", "Op", "Insn", "IN_PORTS", "OUT_PORTS", "wrap",
           "Machine", "MachineError"]

WORD = 48
MASK = (1 << WORD) - 1
N_REGS = 32
R_INDEX = 31
IMM_BITS = 20
INSN_BITS = 48
RAM_DEPTH = 4096
ROM_BASE = 4096
ROM_DEPTH = 1024
ADDR_BITS = 13
MIN_BODY = 2
IN_PORTS = ("d_left", "d_front", "d_right", "closest_sonar", "follow", "vetoed")
OUT_PORTS = ("motor",)


class Op(IntEnum):
    NOP = 0
    ADD = 1
    SUB = 2
    AND = 3
    OR = 4
    MIN = 5
    MAX = 6
    SLT = 7
    SEQ = 8
    CMOV = 9
    MUL = 10
    LD = 11
    ST = 12
    IN = 13
    OUT = 14
    PRED = 15
    LOOP = 16
    HALT = 17


# which ops write rd, and which read a (ra) and r[rb]
WRITES = {Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ, Op.CMOV, Op.MUL, Op.LD,
          Op.IN}
READS_A = {Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ, Op.CMOV, Op.MUL, Op.LD,
           Op.ST}
USES_B = {Op.ADD, Op.SUB, Op.AND, Op.OR, Op.MIN, Op.MAX, Op.SLT, Op.SEQ, Op.MUL}
READS_RB = {Op.CMOV, Op.ST, Op.OUT, Op.PRED}     # r[rb] whatever use_imm says
LATENCY = {op: 1 for op in WRITES} | {Op.LD: 2, Op.MUL: 3}


def latency(op: Op) -> int:
    """Slots from an instruction to the first that may read its result."""
    return LATENCY[op]


def wrap(v: int) -> int:
    """v as a WORD-bit two's-complement value."""
    v &= MASK
    return v - (1 << WORD) if v >> (WORD - 1) else v


@dataclass(frozen=True)
class Insn:
    op: Op
    rd: int = 0
    ra: int = 0
    rb: int = 0
    sh: int = 0
    use_imm: bool = False
    rnd: bool = False
    imm: int = 0

    def __post_init__(self):
        for name in ("rd", "ra", "rb"):
            v = getattr(self, name)
            if not (isinstance(v, int) and 0 <= v < N_REGS):
                raise ValueError(f"{self.op.name}: {name} must be a register 0-{N_REGS - 1}, "
                                 f"not {v!r}")
        if not 0 <= self.sh < 64:
            raise ValueError(f"{self.op.name}: sh must be 0-63, not {self.sh!r}")
        lo, hi = -(1 << (IMM_BITS - 1)), 1 << (IMM_BITS - 1)
        if not lo <= self.imm < hi:
            raise ValueError(f"{self.op.name}: imm {self.imm!r} outside the signed "
                             f"{IMM_BITS}-bit range")

    @property
    def body(self) -> int:
        """LOOP: the number of slots in the loop body."""
        return self.rd | self.ra << 5 | self.rb << 10

    def encode(self) -> int:
        return (int(self.op) | self.rd << 5 | self.ra << 10 | self.rb << 15 | self.sh << 20
                | int(self.use_imm) << 26 | int(self.rnd) << 27
                | (self.imm & ((1 << IMM_BITS) - 1)) << 28)

    @staticmethod
    def decode(word: int) -> "Insn":
        imm = (word >> 28) & ((1 << IMM_BITS) - 1)
        if imm >> (IMM_BITS - 1):
            imm -= 1 << IMM_BITS
        return Insn(Op(word & 31), (word >> 5) & 31, (word >> 10) & 31, (word >> 15) & 31,
                    (word >> 20) & 63, bool((word >> 26) & 1), bool((word >> 27) & 1), imm)

    def reads(self) -> tuple[int, ...]:
        """The registers this instruction reads (r0 and r31 included)."""
        regs = []
        if self.op in READS_A:
            regs.append(self.ra)
        if self.op in READS_RB or (self.op in USES_B and not self.use_imm):
            regs.append(self.rb)
        return tuple(regs)

    def writes(self) -> int | None:
        return self.rd if self.op in WRITES and self.rd != 0 else None


class MachineError(RuntimeError):
    """A program broke the instruction set's contract (named in the message)."""


def _alu(op: Op, a: int, b: int, i: Insn) -> int:
    if op == Op.ADD:
        return a + b
    if op == Op.SUB:
        return a - b
    if op == Op.AND:
        return a & b
    if op == Op.OR:
        return a | b
    if op == Op.MIN:
        return min(a, b)
    if op == Op.MAX:
        return max(a, b)
    if op == Op.SLT:
        return int(a < b)
    if op == Op.SEQ:
        return int(a == b)
    # MUL
    b32 = b & 0xFFFFFFFF
    if b32 >> 31:
        b32 -= 1 << 32
    p = a * b32
    if i.rnd and i.sh:
        p += 1 << (i.sh - 1)
    return p >> i.sh


class Machine:
    """The reference interpreter: registers, data memory, ports; `run(entry)` executes from
    ``entry`` to HALT and counts the slots, checking the timing contract on every read.

    program: instruction words (`Insn.encode`) or Insns; rom: the ROM region's words."""

    def __init__(self, program, rom=()):
        self.program = [p if isinstance(p, Insn) else Insn.decode(int(p)) for p in program]
        if len(rom) > ROM_DEPTH:
            raise ValueError(f"rom holds {len(rom)} words, more than ROM_DEPTH = {ROM_DEPTH}")
        self.rom = [wrap(int(v)) for v in rom]
        self.regs = [0] * N_REGS
        self.ram = [0] * RAM_DEPTH
        self.ports = dict.fromkeys(IN_PORTS, 0)
        self.out = dict.fromkeys(OUT_PORTS, 0)
        self.slots = 0

    # -- memory --------------------------------------------------------------------------------
    def load(self, addr: int) -> int:
        if 0 <= addr < RAM_DEPTH:
            return self.ram[addr]
        if ROM_BASE <= addr < ROM_BASE + len(self.rom):
            return self.rom[addr - ROM_BASE]
        if ROM_BASE <= addr < ROM_BASE + ROM_DEPTH:
            return 0
        raise MachineError(f"load from address {addr}, outside RAM and ROM")

    def store(self, addr: int, value: int) -> None:
        if not 0 <= addr < RAM_DEPTH:
            raise MachineError(f"store to address {addr}, outside RAM (0-{RAM_DEPTH - 1})")
        self.ram[addr] = value

    # -- execution -----------------------------------------------------------------------------
    def run(self, entry: int, max_slots: int = 1 << 22) -> int:
        """Execute from ``entry`` to HALT; returns the slots taken (also added to ``slots``)."""
        prog = self.program
        regs = self.regs
        ready = [0] * N_REGS          # first slot at which each register may be read
        slot = 0
        pc = entry
        kill = 0
        loop = None                   # (start, end, count left, step, iteration)
        index = 0
        while True:
            if not 0 <= pc < len(prog):
                raise MachineError(f"program counter {pc} outside the program")
            if slot >= max_slots:
                raise MachineError(f"no HALT within {max_slots} slots from entry {entry}")
            i = prog[pc]
            op = i.op
            for r in i.reads():
                if r == R_INDEX:
                    if loop is None:
                        raise MachineError(f"pc {pc}: r31 (the loop index) read outside a loop")
                elif ready[r] > slot:
                    raise MachineError(f"pc {pc}: {op.name} reads r{r} {ready[r] - slot} "
                                       f"slot(s) before its result is ready (isa.LATENCY)")
            live = kill == 0
            if kill:
                kill -= 1

            def reg(r):
                return index if r == R_INDEX else regs[r]
            if live:
                if op in USES_B:
                    a, b = reg(i.ra), (i.imm if i.use_imm else reg(i.rb))
                    self._write(i, _alu(op, a, b, i), ready, slot)
                elif op == Op.CMOV:
                    if reg(i.rb) != 0:
                        self._write(i, reg(i.ra), ready, slot)
                    if i.rd:
                        ready[i.rd] = max(ready[i.rd], slot + LATENCY[op])
                elif op == Op.LD:
                    self._write(i, self.load(reg(i.ra) + i.imm), ready, slot)
                elif op == Op.ST:
                    self.store(reg(i.ra) + i.imm, reg(i.rb))
                elif op == Op.IN:
                    if not 0 <= i.imm < len(IN_PORTS):
                        raise MachineError(f"pc {pc}: IN from unknown port {i.imm}")
                    self._write(i, self.ports[IN_PORTS[i.imm]], ready, slot)
                elif op == Op.OUT:
                    if not 0 <= i.imm < len(OUT_PORTS):
                        raise MachineError(f"pc {pc}: OUT to unknown port {i.imm}")
                    self.out[OUT_PORTS[i.imm]] = reg(i.rb)
                elif op == Op.PRED:
                    if reg(i.rb) == 0:
                        kill = i.imm
                elif op == Op.LOOP:
                    if loop is not None:
                        raise MachineError(f"pc {pc}: LOOP inside a loop body")
                    if i.body < MIN_BODY or i.imm < 1:
                        raise MachineError(f"pc {pc}: LOOP needs a body of at least {MIN_BODY} "
                                           f"and a count of at least 1")
                    loop = [pc + 1, pc + i.body, i.imm, i.sh, 0]
                    index = 0
                elif op == Op.HALT:
                    if loop is not None:
                        raise MachineError(f"pc {pc}: HALT inside a loop body")
                    slot += 1
                    self.slots += slot
                    return slot
            elif op in (Op.LOOP,):
                raise MachineError(f"pc {pc}: LOOP inside a nullified region")
            slot += 1
            if loop is not None and pc == loop[1]:
                if kill:
                    raise MachineError(f"pc {pc}: a PRED region crosses the end of a loop body")
                loop[4] += 1
                if loop[4] < loop[2]:
                    pc = loop[0]
                    index = loop[4] * loop[3]
                    continue
                loop = None
            pc += 1

    def _write(self, i: Insn, value: int, ready: list, slot: int) -> None:
        if i.rd == R_INDEX:
            raise MachineError(f"{i.op.name} writes r31, the loop index")
        if i.rd:
            self.regs[i.rd] = wrap(value)
            if i.op != Op.CMOV:
                ready[i.rd] = slot + LATENCY[i.op]
