"""`isa.Machine` compiled (numba), for runs of thousands of ticks.

The same semantics on int64, without the timing-contract checks (a program's schedule is
static, so one `isa.Machine` run of an entry checks it for every run) and with the products
formed in 64 bits, as the golden model forms them. `tests/test_seq_program.py` holds the two
machines equal on the controller program; the RTL is held to `isa.Machine`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from model.jit import cached_njit

from . import isa
from .isa import Insn, Op

__all__ = ["FastMachine"]

_SIGN = np.int64(1 << (isa.WORD - 1))
_MASK = np.int64((1 << isa.WORD) - 1)


_ADD = int(Op.ADD)
_SUB = int(Op.SUB)
_AND = int(Op.AND)
_OR = int(Op.OR)
_MIN = int(Op.MIN)
_MAX = int(Op.MAX)
_SLT = int(Op.SLT)
_SEQ = int(Op.SEQ)
_CMOV = int(Op.CMOV)
_MUL = int(Op.MUL)
_LD = int(Op.LD)
_ST = int(Op.ST)
_IN = int(Op.IN)
_OUT = int(Op.OUT)
_PRED = int(Op.PRED)
_LOOP = int(Op.LOOP)
_HALT = int(Op.HALT)


@njit(inline="always")
def _wrap(v):
    return ((v & _MASK) ^ _SIGN) - _SIGN


@cached_njit("sequencer")
def _run(code, regs, ram, rom, ports, out, entry):
    pc = entry
    slot = 0
    kill = 0
    in_loop = False
    l_start = l_end = l_count = l_step = l_iter = 0
    index = 0
    while True:
        op, rd, ra, rb, sh, use_imm, rnd, imm = code[pc]
        live = kill == 0
        if kill:
            kill -= 1
        a = index if ra == 31 else regs[ra]
        vb = index if rb == 31 else regs[rb]
        bv = imm if use_imm else vb
        res = np.int64(0)
        write = False
        if live:
            if op == _ADD:
                res, write = a + bv, True
            elif op == _SUB:
                res, write = a - bv, True
            elif op == _AND:
                res, write = a & bv, True
            elif op == _OR:
                res, write = a | bv, True
            elif op == _MIN:
                res, write = min(a, bv), True
            elif op == _MAX:
                res, write = max(a, bv), True
            elif op == _SLT:
                res, write = np.int64(a < bv), True
            elif op == _SEQ:
                res, write = np.int64(a == bv), True
            elif op == _CMOV:
                if vb != 0:
                    res, write = a, True
            elif op == _MUL:
                b32 = bv & np.int64(0xFFFFFFFF)
                if b32 >= np.int64(1 << 31):
                    b32 -= np.int64(1 << 32)
                p = a * b32
                if rnd and sh:
                    p += np.int64(1) << (sh - 1)
                res, write = p >> sh, True
            elif op == _LD:
                addr = a + imm
                if addr < isa.RAM_DEPTH:
                    res = ram[addr]
                else:
                    k = addr - isa.ROM_BASE
                    res = rom[k] if k < rom.shape[0] else np.int64(0)
                write = True
            elif op == _ST:
                ram[a + imm] = vb
            elif op == _IN:
                res, write = ports[imm], True
            elif op == _OUT:
                out[imm] = vb
            elif op == _PRED:
                if vb == 0:
                    kill = imm
            elif op == _LOOP:
                in_loop = True
                l_start, l_end, l_count, l_step, l_iter = pc + 1, pc + (rd | ra << 5 | rb << 10), \
                    imm, sh, 0
                index = 0
            elif op == _HALT:
                return slot + 1
        if write and rd != 0:
            regs[rd] = _wrap(res)
        slot += 1
        if in_loop and pc == l_end:
            l_iter += 1
            if l_iter < l_count:
                pc = l_start
                index = l_iter * l_step
                continue
            in_loop = False
        pc += 1


class FastMachine:
    """`isa.Machine`'s interface for running: ``regs``, ``ram``, ``rom``, ``ports``, ``out``,
    ``load``, ``run(entry)``, ``slots``."""

    def __init__(self, program, rom=()):
        insns = [p if isinstance(p, Insn) else Insn.decode(int(p)) for p in program]
        self.code = np.array([(int(i.op), i.rd, i.ra, i.rb, i.sh, int(i.use_imm), int(i.rnd),
                               i.imm) for i in insns], np.int64)
        self.regs = np.zeros(isa.N_REGS, np.int64)
        self.ram = np.zeros(isa.RAM_DEPTH, np.int64)
        self.rom = np.array([isa.wrap(int(v)) for v in rom] or [0], np.int64)
        self._ports = np.zeros(len(isa.IN_PORTS), np.int64)
        self._out = np.zeros(len(isa.OUT_PORTS), np.int64)
        self.slots = 0

    @property
    def ports(self) -> "_Ports":
        return _Ports(self._ports, isa.IN_PORTS)

    @property
    def out(self) -> "_Ports":
        return _Ports(self._out, isa.OUT_PORTS)

    def load(self, addr: int) -> int:
        if 0 <= addr < isa.RAM_DEPTH:
            return int(self.ram[addr])
        return int(self.rom[addr - isa.ROM_BASE])

    def run(self, entry: int) -> int:
        n = _run(self.code, self.regs, self.ram, self.rom, self._ports, self._out, entry)
        self.slots += n
        return n


class _Ports:
    """Port name -> value view of an array."""

    def __init__(self, values: np.ndarray, names: tuple[str, ...]):
        self._values, self._names = values, names

    def __getitem__(self, name: str) -> int:
        return int(self._values[self._names.index(name)])

    def __setitem__(self, name: str, value: int) -> None:
        self._values[self._names.index(name)] = value
