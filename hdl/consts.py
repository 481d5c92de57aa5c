"""Turning `model.fixed` values into Amaranth constants, ROMs and rounding shifts.

One source of truth: every function here takes the integers of `model.fixed.FixedParams` (or the
format constants of `model.fixed`) and never a typed number.

Rounding of a constant multiply, `mulc(v, k, s) = (v k + 2^(s-1)) >> s` (`model.fixed.mulc`), is
built in two forms:

* `mulc_const(v, k, s)`: k and s Python ints, the literal formula.
* `round_shift(p, sh, base)`: the product p = v k already formed, s = base + sh with sh a signal
  (per-class shifts differ).  It uses two exact identities of floor division:
  `(p + 2^(s-1)) >> s == ((p >> (s-1)) + 1) >> 1` and `(p >> a) >> b == p >> (a + b)`, so the
  hardware is a fixed shift by base - 1, a small variable shift by sh and a 1-bit round; no
  rounding constant has to be shifted into place.

Products wider than a DSP block (ECP5 MULT18X18D: 18 x 18) are built by `dsp_mul`, which puts
only block-wide parts of the operands on the blocks and the few bits left on shift-adds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from amaranth.hdl import Const, Module, Mux, Signal, Value, unsigned
from amaranth.lib.wiring import In, Out

from model.fixed import FixedParams
from model.golden import CLASS_COLUMNS

__all__ = ["bits_for", "check_fixed", "class_column", "ShiftColumn", "ClassedUnit", "rom",
           "round_shift", "mulc_const", "DSP_WIDTH", "dsp_mul", "shift_add_mul"]

DSP_WIDTH = 18      # operand width of an ECP5 MULT18X18D (unsigned or signed)


def bits_for(max_value: int) -> int:
    """Width of an unsigned value holding 0..max_value (at least 1 bit)."""
    max_value = int(max_value)
    if max_value < 0:
        raise ValueError(f"bits_for needs a non-negative maximum, not {max_value!r}")
    return max(1, max_value.bit_length())


def check_fixed(fixed) -> FixedParams:
    if not isinstance(fixed, FixedParams):
        raise TypeError(f"fixed must be a model.fixed.FixedParams (model.fixed.derive(params)), "
                        f"not {fixed!r}")
    return fixed


def class_column(fixed: FixedParams, name: str) -> tuple[int, ...]:
    """One column of the golden per-class table (`model.golden.CLASS_COLUMNS`) as Python ints."""
    if name not in CLASS_COLUMNS:
        raise KeyError(f"unknown class column {name!r}; known: {CLASS_COLUMNS}")
    return tuple(int(v) for v in np.asarray(getattr(fixed, name)))


class ClassedUnit:
    """What the per-class pipeline units (`hdl.synapse.SynapseUnit`, `hdl.neuron.MembraneUnit`)
    share: the fixed-point parameters they are built from, the width of the tag carried alongside
    each value, and the number and id width of the classes their look-ups are indexed by.

    Mixed in before `wiring.Component`; a unit sets `_fixed`, `_tag_width` and `_n_classes` before
    it builds its signature (which uses `cls_bits` and `tag_members`)."""

    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    @property
    def tag_width(self) -> int:
        return self._tag_width

    @property
    def n_classes(self) -> int:
        return self._n_classes

    @property
    def cls_bits(self) -> int:
        return bits_for(self._n_classes - 1)

    def tag_members(self) -> dict:
        """The i_tag / o_tag pass-through ports, none when the tag is 0 bits wide."""
        if not self._tag_width:
            return {}
        return {"i_tag": In(self._tag_width), "o_tag": Out(self._tag_width)}


class ShiftColumn:
    """The (k, s) constants of one `mulc` per class, normalised for `round_shift`.

    used: which classes use the constant (others get k = 0, sh = 0: their result is masked).
    base = min(s) over the used classes, sh = s - base."""

    def __init__(self, ks: Sequence[int], ss: Sequence[int], used: Sequence[bool] | None = None):
        if len(ks) != len(ss):
            raise ValueError("ShiftColumn: k and s columns differ in length")
        used = [True] * len(ks) if used is None else [bool(u) for u in used]
        for k, s, u in zip(ks, ss, used):
            if u and (k < 0 or s < 1):
                raise ValueError(f"ShiftColumn: mulc needs k >= 0 and s >= 1, not k={k}, s={s}")
        live = [s for s, u in zip(ss, used) if u]
        self.base = min(live) if live else 1
        self.k = tuple(int(k) if u else 0 for k, u in zip(ks, used))
        self.sh = tuple(int(s) - self.base if u else 0 for s, u in zip(ss, used))
        self.k_bits = bits_for(max(self.k))
        self.sh_bits = bits_for(max(self.sh))


def rom(m: Module, index: Value, values: Sequence[int], *, name: str,
        width: int | None = None) -> Signal:
    """Combinational look-up `values[index]` (0 for an index past the end)."""
    values = [int(v) for v in values]
    if min(values) < 0:
        raise ValueError(f"rom {name!r}: values must be non-negative")
    out = Signal(unsigned(width if width is not None else bits_for(max(values))), name=name)
    with m.Switch(index):
        for i, v in enumerate(values):
            with m.Case(i):
                m.d.comb += out.eq(v)
        with m.Default():
            m.d.comb += out.eq(0)
    return out


def round_shift(p: Value, sh: Value, base: int) -> Value:
    """`(p + 2^(s-1)) >> s` for s = base + sh, exactly (floor division, also for signed p)."""
    if base < 1:
        raise ValueError(f"round_shift: the shift must be at least 1, not base={base}")
    q = p >> (base - 1)
    q = q >> sh
    return (q + 1) >> 1


def mulc_const(v: Value, k: int, s: int) -> Value:
    """`model.fixed.mulc(v, k, s)` with Python-int constants k, s."""
    if k < 0 or s < 1:
        raise ValueError(f"mulc_const: k >= 0 and s >= 1 needed, not k={k}, s={s}")
    return (v * k + (1 << (s - 1))) >> s


def dsp_mul(m: Module, a: Value, b: Value | int, *, name: str, width: int = DSP_WIDTH,
            a_bits: int | None = None) -> Value:
    """a * b exactly (same shape as ``a * b``), b unsigned (a Value or a non-negative int), with
    only `width`-bit parts of the operands on DSP blocks and the rest as shifts and adds.

    Yosys (``mul2dsp``) cuts each operand of a ``*`` into DSP-wide chunks and gives every pair
    of chunks its own block, even a 2-bit one: a 27 x 20 product takes 2 x 2 blocks. With
    b = b_hi 2^r + b_lo (r = len(b) - width low bits) and a = a_hi 2^A + a_lo (a_lo the low A =
    `a_bits` bits, unsigned; a_hi the rest, signed if a is; by default A = len(a), a_lo = a)::

        a b = ((a_lo b_hi) << r)                                 ceil(A / width) blocks
            + sum(b[i] (a << i) for i < r)                       r multiplexed copies of a
            + (sum(a_hi[j] (b_hi << j)) << (A + r))              len(a_hi) copies of b_hi

    (a_hi's sign bit with weight -2^j). For a constant b only its set low bits add terms, and a
    term of a constant b_hi is wiring. Each sum is a balanced tree beside the blocks, added
    after them; its partial sums are ``keep`` signals (``{name}_r{level}_{j}``, m.d.comb):
    otherwise Yosys' ``alumacc`` merges a tree into one multi-operand sum of LUT full adders
    (4x the LUTs) instead of carry chains."""
    if isinstance(b, int):
        if b < 0:
            raise ValueError(f"dsp_mul {name!r}: the constant factor must be non-negative, not {b}")
        b = Const(b)
    if b.shape().signed:
        raise ValueError(f"dsp_mul {name!r}: b must be unsigned, not {b.shape()!r}")
    if a_bits is None:
        a_bits = len(a)
    if not 0 < a_bits <= len(a):
        raise ValueError(f"dsp_mul {name!r}: a_bits must be in 1..{len(a)}, not {a_bits!r}")
    shape = (a * b).shape()
    r = max(0, len(b) - width)
    b_hi, a_hi = b[r:], a[a_bits:]
    a_lo = a.as_unsigned()[:a_bits] if len(a_hi) else a
    total = (a_lo * b_hi) << r
    low = [Mux(b[i], a << i, 0) for i in range(r)
           if not (isinstance(b, Const) and not (b.value >> i) & 1)]
    if low:
        total = total + _tree_sum(m, low, f"{name}_b")
    if len(a_hi):
        a_hi = a_hi.as_signed() if shape.signed else a_hi
        total = total + (shift_add_mul(m, a_hi, b_hi, name=f"{name}_a") << (a_bits + r))
    total = total.as_unsigned()[:shape.width]     # the exact product fits its shape
    return total.as_signed() if shape.signed else total


def shift_add_mul(m: Module, a: Value, b: Value, *, name: str) -> Value:
    """a * b for an unsigned b without DSP blocks: one copy of ``b << j`` per bit j of a (a's
    sign bit with weight -2^j if a is signed), summed as `dsp_mul`'s balanced tree."""
    if b.shape().signed:
        raise ValueError(f"shift_add_mul {name!r}: b must be unsigned, not {b.shape()!r}")
    terms = [Mux(a[j], b << j, 0) for j in range(len(a))]
    if a.shape().signed:
        terms[-1] = -terms[-1]
    return _tree_sum(m, terms, name)


def _tree_sum(m: Module, terms: list[Value], name: str) -> Value:
    """sum(terms) as a balanced tree of two-input adds on ``keep`` signals (see `dsp_mul`)."""
    level = 0
    while len(terms) > 1:
        pairs = [terms[j:j + 2] for j in range(0, len(terms), 2)]
        terms = []
        for j, pair in enumerate(pairs):
            if len(pair) == 1:
                terms.append(pair[0])
                continue
            total = pair[0] + pair[1]
            partial = Signal(total.shape(), name=f"{name}_r{level}_{j}", attrs={"keep": 1})
            m.d.comb += partial.eq(total)
            terms.append(partial)
        level += 1
    return terms[0]
