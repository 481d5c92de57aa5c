"""The sequencer core: the RTL that executes `hdl.seq.isa`, bit- and cycle-exact to `isa.Machine`.

One instruction slot per cycle, no stalls: a four-stage pipeline with in-order write-back and
forwarding, and a fetch unit that runs the hardware loop itself (zero overhead).

    F  pc -> instruction ROM (synchronous read); the loop unit picks the next pc
    D  decode; register file read (two block-RAM copies, one per read port, transparent to the
       write-back of the same cycle); LOOP is taken here
    X  operands (r31 = the instruction's own loop index, carried down the pipe; B = imm, port
       value or r[rb]; the result in M forwarded), ALU, PRED's kill counter, memory address and
       RAM / ROM access (store, or load address), OUT, HALT; the 48 x 32 product (SB_MAC16)
    M  load data (RAM or ROM); MUL: arithmetic shift of the product by sh, rounding increment;
       register file write

A result of slot t is in M while slot t + 1 is in X (forwarded from the M register: the ALU ops,
IN, CMOV), written back while slot t + 2 reads the register file (a transparent read: also LD and
MUL) and in it for every later read: the core serves `isa.LATENCY` (1 / 2 / 3) or any longer
one. A write that does not happen (nullified, CMOV false) is not forwarded: the reader gets the
value before it, as `isa.Machine` does.

Timing: a run's first instruction is fetched in the cycle after its request (``tick`` sampled
with ``busy`` low) and its HALT is taken in X, ``slots`` + 1 cycles after the request; ``done``
(and ``busy`` low) follow one cycle later, `DONE_DELAY` = 3 cycles after ``slots``: a tick
sampled in cycle c strobes ``done`` in cycle c + slots + 3. The init run after reset is timed as
if requested in the last reset cycle: counting the first cycle with reset low as cycle 0, it
strobes ``done`` and drops ``busy`` in cycle slots_init + 2. A new tick may be requested in the
``done`` cycle: the previous run's last write-back is done by then.
"""

from __future__ import annotations

from collections.abc import Sequence

from amaranth.hdl import Cat, ClockSignal, Const, Instance, Module, Mux, Signal, Value, signed
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.frame import D_MAX_M, N_SONARS

from ..consts import bits_for
from . import isa
from .isa import Op

__all__ = ["SequencerCore", "FRAME_WIDTHS", "MOTOR_BITS", "RAM_KINDS"]

# the frame's fields (model.frame: distances in whole mm up to D_MAX_M, a sonar index, a side,
# the last command vetoed)
_DISTANCE_BITS = bits_for(round(D_MAX_M * 1000))
FRAME_WIDTHS = {"d_left": _DISTANCE_BITS, "d_front": _DISTANCE_BITS, "d_right": _DISTANCE_BITS,
                "closest_sonar": bits_for(N_SONARS - 1), "follow": 1, "vetoed": 1}
RAM_KINDS = ("generic", "ice40")
MOTOR_BITS = len(T.L5_NAMES)                    # forward, left, right
COUNT_BITS = isa.IMM_BITS - 1                   # a LOOP count is a positive imm: < 2^19
STEP_BITS = 6                                   # the index step is sh
INDEX_BITS = (COUNT_BITS + STEP_BITS)           # (count - 1) * step < 2^25
KILL_BITS = isa.IMM_BITS
RAM_BITS = (isa.RAM_DEPTH - 1).bit_length()     # the RAM index: the address's low bits
ROM_BITS = (isa.ROM_DEPTH - 1).bit_length()
ROM_SELECT = isa.ROM_BASE.bit_length() - 1      # the address bit that selects the ROM region
SPRAM_WIDTH = 16
SPRAM_ADDRESS = 14
B_BITS = 32                                     # MUL: the low 32 bits of B

# the slots from a writer to the first reader the pipeline serves (see the module docstring)
CORE_LATENCY = {op: 1 for op in isa.WRITES} | {Op.LD: 2, Op.MUL: 2}
assert all(isa.latency(op) >= CORE_LATENCY[op] for op in isa.WRITES), "isa.LATENCY too short"
assert isa.ROM_BASE == 1 << ROM_SELECT and isa.RAM_DEPTH <= isa.ROM_BASE
assert isa.ADDR_BITS == ROM_SELECT + 1 and isa.ROM_DEPTH <= isa.ROM_BASE
assert len(FRAME_WIDTHS) == len(isa.IN_PORTS) and tuple(FRAME_WIDTHS) == isa.IN_PORTS
assert isa.WORD % SPRAM_WIDTH == 0 and isa.RAM_DEPTH <= 1 << SPRAM_ADDRESS


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def shift_right(value: Value, amount: Value, width: int) -> Value:
    """Bits [0, width) of ``value`` (two's complement) shifted right arithmetically by
    ``amount``: a log shifter from the largest step down, each stage only as wide as the stages
    after it need (width + 2^k - 1 bits after the step of 2^k), 2:1 muxes of a LUT each. (A
    Yosys ``$sshr`` shifts the whole value at every stage: 1.7x the LUTs here.)"""
    v = value
    for k in reversed(range(len(amount))):
        step = 1 << k
        w = width + step - 1
        ext = Cat(v, v[-1].replicate(max(0, w + step - len(v))))
        v = Mux(amount[k], ext[step:step + w], ext[:w])
    return v[:width]


class SequencerCore(wiring.Component):
    """The sequencer: `isa.Machine` in RTL, one instruction slot per cycle.

    After reset the core runs ``program`` from address 0 to its first (live) HALT, the init
    run, with ``busy`` high; then it idles until ``tick``. Each tick runs from ``tick_entry`` to
    HALT. Register file, data RAM and the motor port keep their contents between runs (the RAM
    and registers also across a reset: they are initialised only at configuration).

    Timing contract (`DONE_DELAY`): ``done`` strobes exactly ``slots`` + `DONE_DELAY` cycles
    after the cycle in which ``tick`` was sampled, ``slots`` being what ``Machine.run`` returns;
    for the init run, in cycle ``slots`` + `DONE_DELAY` - 1 counting the first cycle out of reset
    as cycle 0. ``busy`` is low from the ``done`` cycle on.

    Resources (iCE40UP5K, ``ram="ice40"``): the product takes 6 SB_MAC16; the register file
    two copies of 32 x 48 bits (3 SB_RAM40_4K each), the instruction and data ROMs block RAM
    sized to ``program`` and ``rom``, the data RAM three SB_SPRAM256KA.

    Parameters
    ----------
    program : sequence of int
        Instruction words (`isa.Insn.encode`), address 0 first; address 0 is the init entry.
    rom : sequence of int
        The ROM region's words (address `isa.ROM_BASE` + i), at most `isa.ROM_DEPTH`; negative
        values are two's complement WORD bits. Addresses past ``len(rom)`` in the region read 0.
    tick_entry : int
        The program address where a tick starts.
    ram : "generic" or "ice40"
        The data RAM: an Amaranth memory (simulation), or three SB_SPRAM256KA (iCE40UP5K
        single-port RAM, 16K x 16 each). Same timing either way.

    Members
    -------
    tick : In(1)
        Request a tick. Taken in a cycle where ``busy`` is low (the frame inputs are latched in
        that cycle); while busy it is ignored and sets ``overrun``.
    d_left, d_front, d_right : In(11)
        Frame inputs: `isa.IN_PORTS` 0, 1, 2 (what ``IN`` reads, as latched at the request).
    closest_sonar : In(4)
        Frame input, port 3.
    follow : In(1)
        Frame input, port 4.
    vetoed : In(1)
        Frame input, port 5.
    rb_addr : In(isa.ADDR_BITS)
        Readback address: a data-memory address (RAM or ROM region, as `isa.Machine.load`).
    busy : Out(1)
        High during the init run and during a tick (from the cycle after the request up to the
        ``done`` cycle, exclusive).
    done : Out(1)
        One-cycle strobe: a run's HALT has committed (every store and OUT of the run is done).
        ``busy`` is low in that cycle; a new tick may be requested in it. Also strobes at the
        end of the init run.
    overrun : Out(1)
        Sticky (until reset): a ``tick`` came while busy.
    motor : Out(3)
        The low 3 bits of the last value OUT wrote to port 0 (0 after reset).
    rb_data : Out(isa.WORD)
        The data-memory word at the ``rb_addr`` of `RB_LATENCY` cycles earlier. Valid only while
        ``busy`` is low in both cycles (the RAM is single-port: readback uses it when idle).
        Addresses outside both regions alias into them.
    """

    DONE_DELAY = 3
    RB_LATENCY = 1

    def __init__(self, *, program: Sequence[int], rom: Sequence[int] = (), tick_entry: int,
                 ram: str = "generic"):
        if isinstance(program, (str, bytes)) or not isinstance(program, Sequence):
            raise TypeError(f"program must be a sequence of instruction words, not {program!r}")
        if len(program) == 0:
            raise ValueError("program must hold at least one instruction word, not none")
        for pc, w in enumerate(program):
            if not _int(w) or not 0 <= w < 1 << isa.INSN_BITS:
                raise ValueError(f"program[{pc}] must be a {isa.INSN_BITS}-bit instruction word "
                                 f"(an int from Insn.encode), not {w!r}")
            if w & 31 >= len(Op):
                raise ValueError(f"program[{pc}] = {w:#x} has op {w & 31}, not an isa.Op")
        if isinstance(rom, (str, bytes)) or not isinstance(rom, Sequence):
            raise TypeError(f"rom must be a sequence of words, not {rom!r}")
        if len(rom) > isa.ROM_DEPTH:
            raise ValueError(f"rom holds {len(rom)} words, more than ROM_DEPTH = "
                             f"{isa.ROM_DEPTH}")
        for i, v in enumerate(rom):
            if not _int(v) or not -(1 << (isa.WORD - 1)) <= v < 1 << isa.WORD:
                raise ValueError(f"rom[{i}] must be a {isa.WORD}-bit word (an int, negative as "
                                 f"two's complement), not {v!r}")
        if not _int(tick_entry) or not 0 <= tick_entry < len(program):
            raise ValueError(f"tick_entry must be a program address 0-{len(program) - 1}, "
                             f"not {tick_entry!r}")
        if ram not in RAM_KINDS:
            raise ValueError(f"ram must be one of {', '.join(map(repr, RAM_KINDS))}, "
                             f"not {ram!r}")
        self._program = tuple(program)
        self._rom = tuple(v & isa.MASK for v in rom)
        self._tick_entry = tick_entry
        self._ram = ram
        members = {"tick": In(1)}
        members.update({name: In(w) for name, w in FRAME_WIDTHS.items()})
        members.update({
            "rb_addr": In(isa.ADDR_BITS),
            "busy": Out(1, init=1), "done": Out(1), "overrun": Out(1),
            "motor": Out(MOTOR_BITS), "rb_data": Out(isa.WORD),
        })
        super().__init__(members)

    @property
    def program(self) -> tuple[int, ...]:
        return self._program

    @property
    def rom(self) -> tuple[int, ...]:
        """The ROM words as stored (WORD-bit unsigned)."""
        return self._rom

    @property
    def tick_entry(self) -> int:
        return self._tick_entry

    @property
    def ram(self) -> str:
        return self._ram

    @property
    def pc_bits(self) -> int:
        """Width of the program counter (it may run one past the program: the fetch shadow)."""
        return max(1, len(self._program).bit_length())

    def elaborate(self, platform):
        m = Module()
        W = isa.WORD
        pcw = self.pc_bits

        # -- memories ---------------------------------------------------------------------------
        m.submodules.imem = imem = Memory(shape=isa.INSN_BITS, depth=len(self._program),
                                          init=self._program)
        i_port = imem.read_port()
        m.submodules.rf_a = rf_a = Memory(shape=W, depth=isa.N_REGS, init=[])
        m.submodules.rf_b = rf_b = Memory(shape=W, depth=isa.N_REGS, init=[])
        # transparent: a read in the cycle of the write to its register gets the new value (the
        # result of the instruction two slots ahead, written back while this one is in D)
        wa_port, wb_port = rf_a.write_port(), rf_b.write_port()
        ra_port = rf_a.read_port(transparent_for=[wa_port])
        rb_port = rf_b.read_port(transparent_for=[wb_port])
        if self._rom:
            m.submodules.drom = drom = Memory(shape=W, depth=len(self._rom), init=self._rom)
            rom_port = drom.read_port()
            rom_data = rom_port.data
        else:
            rom_port, rom_data = None, Const(0, W)

        # -- request, frame latch, status ----------------------------------------------------------
        start = Signal()
        halt = Signal()                       # a live HALT in X this cycle
        m.d.comb += start.eq(self.tick & ~self.busy)
        frame = [Signal(w, name=f"frame_{n}") for n, w in FRAME_WIDTHS.items()]
        with m.If(start):
            m.d.sync += [f.eq(getattr(self, n)) for f, n in zip(frame, FRAME_WIDTHS)]
            m.d.sync += self.busy.eq(1)
        with m.If(self.tick & self.busy):
            m.d.sync += self.overrun.eq(1)
        with m.If(halt):
            m.d.sync += self.busy.eq(0)
        m.d.sync += self.done.eq(halt)

        # -- F: program counter and loop unit ---------------------------------------------------
        pc = Signal(pcw)
        f_valid = Signal(init=1)
        lp_active = Signal()
        lp_start = Signal(pcw)
        lp_end = Signal(pcw)
        lp_left = Signal(COUNT_BITS)          # iterations still to start
        lp_step = Signal(STEP_BITS)
        index = Signal(INDEX_BITS)            # the loop index of the instruction at pc; 0 outside
        m.d.comb += i_port.addr.eq(pc)
        at_end = Signal()
        m.d.comb += at_end.eq(lp_active & (pc == lp_end))
        with m.If(f_valid):
            with m.If(at_end & (lp_left != 0)):
                m.d.sync += [pc.eq(lp_start), lp_left.eq(lp_left - 1),
                             index.eq(index + lp_step)]
            with m.Else():
                m.d.sync += pc.eq(pc + 1)
                with m.If(at_end):
                    m.d.sync += [lp_active.eq(0), index.eq(0)]

        # -- D: decode, register file read ------------------------------------------------------
        d_valid = Signal()
        d_index = Signal(INDEX_BITS)
        m.d.sync += [d_valid.eq(f_valid & ~halt), d_index.eq(index)]
        insn = i_port.data
        op = insn[0:5]
        rd, ra, rb = insn[5:10], insn[10:15], insn[15:20]
        sh, use_imm, rnd = insn[20:26], insn[26], insn[27]
        imm = insn[28:48].as_signed()
        m.d.comb += [ra_port.addr.eq(ra), rb_port.addr.eq(rb)]

        def is_op(*ops):
            return Cat(*(op == o for o in ops)).any()

        uses_b = is_op(*isa.USES_B)
        in_val = Signal(max(FRAME_WIDTHS.values()))
        with m.Switch(imm[:3]):
            for p, f in enumerate(frame):
                with m.Case(p):
                    m.d.comb += in_val.eq(f)

        with m.If(d_valid & (op == Op.LOOP) & ~halt):
            # the pc being fetched now is the body's first address (LOOP is never a body's end)
            m.d.sync += [lp_active.eq(1), lp_start.eq(pc), lp_end.eq(pc + insn[5:20] - 1),
                         lp_left.eq(imm - 1), lp_step.eq(sh)]
        with m.If(start):
            m.d.sync += [pc.eq(self._tick_entry), f_valid.eq(1), lp_active.eq(0), index.eq(0)]
        with m.If(halt):
            m.d.sync += f_valid.eq(0)

        # D -> X
        x = {n: Signal(w, name=f"x_{n}") for n, w in (
            ("valid", 1), ("rd", 5), ("we", 1), ("sh", 6), ("rnd", 1), ("inv", 1), ("rsum", 1),
            ("lsel", 2), ("minmax", 1), ("max", 1), ("flag", 1), ("slt", 1), ("cmov", 1),
            ("mul", 1), ("ld", 1), ("st", 1), ("mem", 1), ("out", 1), ("pred", 1), ("halt", 1),
            ("fwd_a", 1), ("fwd_b", 1), ("a31", 1), ("bc", 1))}
        x_imm = Signal(signed(isa.IMM_BITS))
        x_index = Signal(INDEX_BITS)              # r31 of this instruction
        x_bconst = Signal(signed(INDEX_BITS + 1))  # B if not a register: imm, port value, index
        m_we = Signal()                           # the instruction in M writes m_rd
        m_rd = Signal(5)
        a31 = ra == isa.R_INDEX
        bc = (uses_b & use_imm) | (rb == isa.R_INDEX) | (op == Op.IN)
        bconst = Mux(op == Op.IN, in_val, Mux(uses_b & use_imm, imm, d_index))
        # forwarding: from the instruction now in X (its result in M next cycle, if it writes:
        # known there); the one now in M is written back this cycle (a transparent read)
        m.d.sync += [
            x["valid"].eq(d_valid & ~halt),
            x["rd"].eq(rd), x["we"].eq(is_op(*isa.WRITES) & (rd != 0)),
            x["sh"].eq(sh), x["rnd"].eq(rnd), x_imm.eq(imm),
            x["fwd_a"].eq(x["we"] & (x["rd"] == ra) & ~a31),
            x["fwd_b"].eq(x["we"] & (x["rd"] == rb) & ~bc),
            x["a31"].eq(a31), x_index.eq(d_index),
            x["bc"].eq(bc), x_bconst.eq(bconst),
            x["inv"].eq(is_op(Op.SUB, Op.SLT, Op.MIN, Op.MAX)),
            x["rsum"].eq(is_op(Op.ADD, Op.SUB)),
            # the logic result: 0 a & b, 1 a | b, 2 a (CMOV), 3 b (IN: B is the port value)
            x["lsel"].eq(Mux(op == Op.OR, 1, Mux(op == Op.CMOV, 2, Mux(op == Op.IN, 3, 0)))),
            x["minmax"].eq(is_op(Op.MIN, Op.MAX)), x["max"].eq(op == Op.MAX),
            x["flag"].eq(is_op(Op.SLT, Op.SEQ)), x["slt"].eq(op == Op.SLT),
            x["cmov"].eq(op == Op.CMOV), x["mul"].eq(op == Op.MUL),
            x["ld"].eq(op == Op.LD), x["st"].eq(op == Op.ST), x["mem"].eq(is_op(Op.LD, Op.ST)),
            x["out"].eq(op == Op.OUT), x["pred"].eq(op == Op.PRED),
            x["halt"].eq(op == Op.HALT),
        ]

        # -- X: operands, ALU, predication, memory access ----------------------------------------
        m_res = Signal(W)
        a = Signal(signed(W))
        b = Signal(signed(W))
        m.d.comb += [
            a.eq(Mux(x["fwd_a"] & m_we, m_res, Mux(x["a31"], x_index, ra_port.data))),
            b.eq(Mux(x["fwd_b"] & m_we, m_res, Mux(x["bc"], x_bconst, rb_port.data))),
        ]
        kill = Signal(KILL_BITS)
        live = Signal()
        b_zero = Signal()
        m.d.comb += [live.eq(x["valid"] & (kill == 0)), b_zero.eq(b == 0),
                     halt.eq(live & x["halt"])]
        with m.If(x["valid"]):
            with m.If(live & x["pred"] & b_zero):
                m.d.sync += kill.eq(x_imm)
            with m.Elif(kill != 0):
                m.d.sync += kill.eq(kill - 1)

        # a + B, or a - B = a + ~B + 1 (SUB, and the signed compare of SLT, MIN, MAX): 49 bits,
        # the carry-in as a low bit of both operands so that it is one carry chain
        inv = x["inv"]
        bx = Mux(inv, ~b, b)
        wide = Signal(signed(W + 2))
        m.d.comb += wide.eq(Cat(inv, a).as_signed() + Cat(inv, bx).as_signed())
        total = wide[1:W + 2]                     # a + B or a - B, exact (49 bits)
        lt = total[W]
        eq = Signal()
        m.d.comb += eq.eq(a == b)
        pick_b = Mux(x["max"], lt, ~lt)
        lsel = Mux(x["minmax"], Cat(pick_b, Const(1, 1)), x["lsel"])
        logic = Mux(lsel[1], Mux(lsel[0], b, a), Mux(lsel[0], a | b, a & b))
        flag = Mux(x["slt"], lt, eq)
        res = Mux(x["rsum"], total[:W], Mux(x["flag"], flag, logic))

        # data memory: one port, the instruction's address in X, else the readback address
        port_addr = Signal(isa.ADDR_BITS)
        ram_we = Signal()
        ram_rdata = Signal(W)
        m.d.comb += [
            port_addr.eq(Mux(x["valid"] & x["mem"], a[:isa.ADDR_BITS] + x_imm[:isa.ADDR_BITS],
                             self.rb_addr)),
            ram_we.eq(live & x["st"] & (port_addr[RAM_BITS:] == 0)),
        ]
        if rom_port is not None:
            m.d.comb += rom_port.addr.eq(port_addr[:ROM_BITS])
        self._data_ram(m, port_addr[:RAM_BITS], b, ram_we, ram_rdata)
        with m.If(live & x["out"]):
            m.d.sync += self.motor.eq(b[:MOTOR_BITS])

        # X -> M
        mm = {n: Signal(w, name=f"m_{n}") for n, w in (
            ("ld", 1), ("mul", 1), ("sh", 6), ("rnd", 1), ("rom", 1), ("rom_ok", 1))}
        m_prod = Signal(signed(W + B_BITS))
        m.d.sync += [
            m_we.eq(live & x["we"] & ~(x["cmov"] & b_zero)), m_rd.eq(x["rd"]),
            m_res.eq(res), mm["ld"].eq(x["ld"]), mm["mul"].eq(x["mul"]),
            mm["sh"].eq(x["sh"]), mm["rnd"].eq(x["rnd"]),
            mm["rom"].eq(port_addr[ROM_SELECT]),
            mm["rom_ok"].eq(port_addr[:ROM_BITS] < len(self._rom)),
            m_prod.eq(a * b[:B_BITS].as_signed()),
        ]

        # -- M: load data, the product's shift and rounding, write back -------------------------
        load = Signal(W)
        m.d.comb += [load.eq(Mux(mm["rom"], Mux(mm["rom_ok"], rom_data, 0), ram_rdata)),
                     self.rb_data.eq(load)]
        # bits sh-1 .. sh+47 of the product (sign-extended): the result and its rounding bit;
        # (p + 2^(sh-1)) >> sh = (p >> sh) + bit sh-1 of p, the guard bit being 0 for sh = 0
        shifted = shift_right(Cat(Const(0, 1), m_prod), mm["sh"], W + 1)
        product = (shifted[1:] + (mm["rnd"] & shifted[0]))[:W]
        wdata = Signal(W)
        m.d.comb += wdata.eq(Mux(mm["mul"], product, Mux(mm["ld"], load, m_res)))
        for port in (wa_port, wb_port):
            m.d.comb += [port.addr.eq(m_rd), port.data.eq(wdata), port.en.eq(m_we)]
        return m

    def _data_ram(self, m: Module, addr, wdata, we, rdata) -> None:
        """The RAM_DEPTH x WORD single-port data RAM: read data the cycle after the address."""
        if self._ram == "generic":
            m.submodules.dram = dram = Memory(shape=isa.WORD, depth=isa.RAM_DEPTH, init=[])
            rp, wp = dram.read_port(), dram.write_port()
            m.d.comb += [rp.addr.eq(addr), rdata.eq(rp.data),
                         wp.addr.eq(addr), wp.data.eq(wdata), wp.en.eq(we)]
            return
        for k in range(isa.WORD // SPRAM_WIDTH):
            lo = k * SPRAM_WIDTH
            m.submodules[f"spram_{k}"] = Instance(
                "SB_SPRAM256KA",
                i_ADDRESS=Cat(addr, Const(0, SPRAM_ADDRESS - len(addr))),
                i_DATAIN=wdata[lo:lo + SPRAM_WIDTH], i_MASKWREN=Const(0b1111, 4), i_WREN=we,
                i_CHIPSELECT=Const(1, 1), i_CLOCK=ClockSignal("sync"), i_STANDBY=Const(0, 1),
                i_SLEEP=Const(0, 1), i_POWEROFF=Const(1, 1),
                o_DATAOUT=rdata[lo:lo + SPRAM_WIDTH])
