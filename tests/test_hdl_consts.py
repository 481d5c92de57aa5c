# amaranth: UnusedElaboratable=no
"""`hdl.consts.dsp_mul` and `shift_add_mul` against Python's integer product, and
`hdl.lane.common.bit_at` against Python's bit of an integer (Amaranth simulator,
combinational)."""

import random

import pytest
from amaranth.hdl import Module, Signal, signed, unsigned
from amaranth.sim import Simulator

from hdl.consts import dsp_mul, shift_add_mul
from hdl.lane.common import bit_at

N_RANDOM = 300


def products(a_shape, b, pairs, a_bits=None, mul=None):
    """dsp_mul(a, b) (or ``mul(m, a, b)``) for each (a, b) pair (b a Signal of shape b, or the
    int b itself)."""
    m = Module()
    a = Signal(a_shape)
    b_sig = Signal(b) if not isinstance(b, int) else None
    if mul is None:
        p = dsp_mul(m, a, b if b_sig is None else b_sig, name="p", a_bits=a_bits)
        assert p.shape() == (a * (b if b_sig is None else b_sig)).shape()
    else:
        p = mul(m, a, b_sig)
    out = Signal(p.shape())
    m.d.comb += out.eq(p)
    got = []

    async def bench(ctx):
        for va, vb in pairs:
            ctx.set(a, va)
            if b_sig is not None:
                ctx.set(b_sig, vb)
            got.append(ctx.get(out))

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    return got


def edges(shape):
    lo, hi = (-(1 << (shape.width - 1)), (1 << (shape.width - 1)) - 1) if shape.signed else \
        (0, (1 << shape.width) - 1)
    return lo, hi, [lo, lo + 1, -1 if shape.signed else 1, 0, 1, hi - 1, hi]


@pytest.mark.parametrize("a_shape,b_shape,a_bits", [
    (unsigned(27), unsigned(20), None),   # z k_rec: 2-bit residual
    (unsigned(27), unsigned(26), None),   # x U: 8-bit residual
    (unsigned(26), unsigned(24), None),   # y ASE: 6-bit residual
    (unsigned(27), unsigned(18), None),   # no residual
    (signed(45), unsigned(22), None),     # signed a
    (unsigned(27), unsigned(20), 18),     # a's top 9 bits as shift-adds too
    (signed(45), unsigned(20), 36),       # ... signed
])
def test_dsp_mul_is_the_product(a_shape, b_shape, a_bits):
    rng = random.Random(0)
    a_lo, a_hi, a_edges = edges(a_shape)
    b_lo, b_hi, b_edges = edges(b_shape)
    pairs = [(a, b) for a in a_edges for b in b_edges]
    pairs += [(rng.randint(a_lo, a_hi), rng.randint(b_lo, b_hi)) for _ in range(N_RANDOM)]
    assert products(a_shape, b_shape, pairs, a_bits) == [a * b for a, b in pairs]


@pytest.mark.parametrize("a_shape,k,a_bits", [
    (signed(45), 838861, None),       # 20 bits, low bits 01 (k_leak)
    (signed(45), 838861, 36),
    (unsigned(26), 563940, 18),       # 20 bits, low bits 00 (k_gate)
    (unsigned(26), 2 ** 20 - 1, 18),
])
def test_dsp_mul_constant_factor(a_shape, k, a_bits):
    rng = random.Random(1)
    a_lo, a_hi, a_edges = edges(a_shape)
    pairs = [(a, k) for a in a_edges + [rng.randint(a_lo, a_hi) for _ in range(N_RANDOM)]]
    assert products(a_shape, k, pairs, a_bits) == [a * k for a, _ in pairs]


@pytest.mark.parametrize("a_shape,b_shape", [
    (signed(9), unsigned(20)),        # the top bits of the membrane's I - u times k_leak
    (unsigned(9), unsigned(18)),
    (signed(2), unsigned(5)),
])
def test_shift_add_mul_is_the_product(a_shape, b_shape):
    rng = random.Random(2)
    a_lo, a_hi, a_edges = edges(a_shape)
    b_lo, b_hi, b_edges = edges(b_shape)
    pairs = [(a, b) for a in a_edges for b in b_edges]
    pairs += [(rng.randint(a_lo, a_hi), rng.randint(b_lo, b_hi)) for _ in range(N_RANDOM)]

    def mul(m, a, b):
        return shift_add_mul(m, a, b, name="p")
    assert products(a_shape, b_shape, pairs, mul=mul) == [a * b for a, b in pairs]
    with pytest.raises(ValueError, match="unsigned"):
        shift_add_mul(Module(), Signal(a_shape), Signal(signed(4)), name="p")


def test_dsp_mul_rejects_bad_arguments():
    m = Module()
    with pytest.raises(ValueError, match="unsigned"):
        dsp_mul(m, Signal(8), Signal(signed(20)), name="p")
    with pytest.raises(ValueError, match="-3"):
        dsp_mul(m, Signal(8), -3, name="p")
    with pytest.raises(ValueError, match="a_bits must be in 1..8, not 9"):
        dsp_mul(m, Signal(8), Signal(20), name="p", a_bits=9)
    Simulator(m)                      # m elaborates (and is not reported as unused)


@pytest.mark.parametrize("width,index_bits", [(100, 7), (110, 7), (100, 8), (130, 8), (64, 7),
                                              (40, 6), (100, 6)])
def test_bit_at_is_the_bit_select(width, index_bits):
    """`hdl.lane.common.bit_at` on every index (past the end too) of random vectors: the bit,
    0 past the end."""
    rng = random.Random(width * 10 + index_bits)
    m = Module()
    vec, idx = Signal(width), Signal(index_bits)
    out = Signal()
    m.d.comb += out.eq(bit_at(vec, idx))
    values = [rng.getrandbits(width) for _ in range(4)] + [(1 << width) - 1]
    got, want = [], []

    async def bench(ctx):
        for v in values:
            ctx.set(vec, v)
            for i in range(1 << index_bits):
                ctx.set(idx, i)
                got.append(ctx.get(out))
                want.append((v >> i) & 1)

    sim = Simulator(m)
    sim.add_testbench(bench)
    sim.run()
    assert got == want
    with pytest.raises(TypeError, match="unsigned"):
        bit_at(vec, Signal(signed(8)))
