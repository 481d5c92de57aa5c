"""The sequencer's instruction set (`hdl.seq.isa`) and assembler (`hdl.seq.asm`): encoding, the
reference interpreter's semantics and its refusals, and the schedules the assembler makes."""

from __future__ import annotations

import pytest

from hdl.seq import isa
from hdl.seq.asm import INDEX, Builder, Region
from hdl.seq.isa import Insn, Machine, MachineError, Op

R = Region("data", 0, 64)


def _machine(build) -> tuple[Machine, dict]:
    b = Builder()
    b.entry("main")
    regs = build(b)
    b.halt()
    p = b.assemble()
    m = Machine(p.words, rom=[7, -3])
    assert m.run(p.entries["main"]) == p.slots["main"]
    return m, regs


def test_encoding_round_trip():
    for i in (Insn(Op.MUL, 3, 4, 5, 63, True, True, -(1 << 19)),
              Insn(Op.LOOP, 31, 31, 31, 7, False, False, (1 << 19) - 1), Insn(Op.HALT)):
        w = i.encode()
        assert 0 <= w < 1 << isa.INSN_BITS and Insn.decode(w) == i
    with pytest.raises(ValueError, match="imm 524288"):
        Insn(Op.ADD, 1, 0, 0, imm=1 << 19)
    with pytest.raises(ValueError, match="rd must be a register"):
        Insn(Op.ADD, 32)


def test_alu_mul_and_wrap():
    def prog(b):
        a, c, p, q, w = b.regs("a", "c", "p", "q", "w")
        b.li(a, -7)
        b.mulc(p, a, 3, 1)                   # (-21 + 1) >> 1 = -10
        b.mul(q, a, 1, 1)                    # floor(-7 / 2) = -4
        b.li(c, 1)
        b.mul(w, c, 1 << 18)
        b.mul(w, w, 1 << 18)
        b.mul(w, w, 1 << 11)                 # 2^47 wraps to -2^47
        return dict(p=p, q=q, w=w)
    m, r = _machine(prog)
    assert m.regs[r["p"].n] == -10 and m.regs[r["q"].n] == -4
    assert m.regs[r["w"].n] == -(1 << 47)


def test_mul_takes_the_low_32_bits_of_b():
    def prog(b):
        a, big, p = b.regs("a", "big", "p")
        b.li(a, 3)
        b.li(big, 1)
        b.mul(big, big, 1 << 18)
        b.mul(big, big, 1 << 14)              # 2^32: its low 32 bits are 0
        b.add(big, big, -1)                   # 2^32 - 1: low 32 bits read as -1
        b.mul(p, a, big)
        return dict(p=p)
    m, r = _machine(prog)
    assert m.regs[r["p"].n] == -3


def test_cmov_pred_and_rom():
    def prog(b):
        x, y, one, zero, t = b.regs("x", "y", "one", "zero", "t")
        b.li(x, 5)
        b.li(one, 1)
        b.li(zero, 0)
        b.cmov(x, one, zero)                  # not taken: x stays 5
        b.ld(y, Region("rom", isa.ROM_BASE, 2), 1)
        with b.when(zero):
            b.li(y, 99)
            with b.when(one):
                b.li(y, 98)
        with b.when(one):
            b.st(R, x, 3)
            b.add(t, y, 0)
        return dict(x=x, y=y, t=t)
    m, r = _machine(prog)
    assert m.regs[r["x"].n] == 5 and m.regs[r["y"].n] == -3 and m.ram[3] == 5
    assert m.regs[r["t"].n] == -3


def test_loop_index_and_carried_value():
    def prog(b):
        acc, v = b.regs("acc", "v")
        b.li(acc, 0)
        with b.loop(5, 2):
            b.add(v, INDEX, 1)
            b.mul(v, v, 3)                    # MUL: 3 slots, the body is padded for acc
            b.add(acc, acc, v)
            b.st(R, v, 0, INDEX)
        return dict(acc=acc)
    m, r = _machine(prog)
    assert m.ram[0:10:2] == [3, 9, 15, 21, 27] and m.regs[r["acc"].n] == 75


def test_scheduler_respects_latency_and_reorders():
    b = Builder()
    b.entry("main")
    x, y, z = b.regs("x", "y", "z")
    b.ld(x, R, 0)
    b.add(y, x, 1)                            # waits 2 slots for the load
    b.li(z, 4)                                # independent: moved into the gap
    b.halt()
    p = b.assemble()
    ops = [Insn.decode(w).op for w in p.words]
    assert ops == [Op.LD, Op.ADD, Op.ADD, Op.HALT]     # ld; li z; add y; halt
    assert Insn.decode(p.words[1]).rd == z.n


@pytest.mark.parametrize("words, message", [
    ([Insn(Op.ADD, 1, 0, use_imm=True, imm=1), Insn(Op.MUL, 2, 1, use_imm=True, imm=2),
      Insn(Op.ADD, 3, 2, use_imm=True, imm=0), Insn(Op.HALT)], "before its result is ready"),
    ([Insn(Op.ST, 0, 0, 0, imm=isa.ROM_BASE), Insn(Op.HALT)], "store to address 4096"),
    ([Insn(Op.LD, 1, 0, imm=-1), Insn(Op.HALT)], "load from address -1"),
    ([Insn(Op.ADD, 1, 31, use_imm=True), Insn(Op.HALT)], "r31 .* read outside a loop"),
    ([Insn(Op.LOOP, 1, imm=2), Insn(Op.HALT)], "body of at least 2"),
    ([Insn(Op.LOOP, 2, imm=2), Insn(Op.NOP), Insn(Op.HALT), Insn(Op.HALT)], "HALT inside"),
    ([Insn(Op.NOP)], "outside the program"),
])
def test_machine_refuses(words, message):
    with pytest.raises(MachineError, match=message):
        Machine(words).run(0)


def test_builder_refuses():
    b = Builder()
    with b.loop(2):
        with pytest.raises(RuntimeError, match="do not nest"):
            with b.loop(2):
                pass
    with b.when(b.reg()):
        with pytest.raises(RuntimeError, match="predicated region"):
            with b.loop(2):
                pass
    with pytest.raises(ValueError, match="store to ROM"):
        b.st(Region("rom", isa.ROM_BASE, 4), b.reg())
    with pytest.raises(ValueError, match="outside RAM and ROM"):
        Region("bad", isa.RAM_DEPTH - 1, 2)
