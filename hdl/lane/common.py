"""What the lane controller's blocks and its top (`hdl.controller`) share: the index widths of
the network (`model.topology`) and a few small circuit helpers."""

from __future__ import annotations

from amaranth.hdl import Array, Const, Signal, Value, signed

from model import topology as T
from model.frame import N_SONARS

from ..consts import bits_for, mulc_const

__all__ = ["N_MOVES", "NEURON_BITS", "TERM_BITS", "NID", "TID", "J_BITS", "M_BITS", "N_SLOTS",
           "NO_CLUSTER", "CLUSTER_BITS", "N_L1_CLUSTERS", "SONAR_BITS", "pick", "fields",
           "mul_const", "mulc_small", "bit_vector", "signed_bits", "layer4_offset", "fires",
           "bit_at"]

N_MOVES = len(T.L5_NAMES)                       # forward, left, right
NEURON_BITS = bits_for(T.N_NEURONS - 1)
TERM_BITS = bits_for(T.N_TERMINALS - 1)
NID = signed(NEURON_BITS + 1)                   # a neuron index or -1 (none)
TID = signed(TERM_BITS + 1)                     # a terminal index or -1
J_BITS = bits_for(T.N_L4 - 1)                   # a layer-4 neuron, as an offset from its base
M_BITS = bits_for(N_MOVES - 1)                  # a movement
N_SLOTS = T.N_NEURONS                           # neuron slots
NO_CLUSTER = T.N_CLUSTERS                       # cluster ROM value of the layer-5 neurons
CLUSTER_BITS = bits_for(NO_CLUSTER)
N_L1_CLUSTERS = len(T.L1_CLUSTERS)
SONAR_BITS = bits_for(N_SONARS - 1)


def pick(items, index):
    """items[index] for a Value index, as a multiplexer. (A variable ``word_select`` with a
    stride that is not a power of two is a multiplication by the stride, which synthesis maps to
    a DSP block.)"""
    return Array(items)[index]


def fields(word, width: int, n: int) -> list:
    """The n fields of ``width`` bits of a word, field 0 in the low bits."""
    return [word.word_select(k, width) for k in range(n)]


def mul_const(v, c: int):
    """v * c for a small integer constant, as shifts and adds of c's binary digits."""
    if c == 0:
        return Const(0)
    terms = [v << i for i in range(abs(c).bit_length()) if (abs(c) >> i) & 1]
    acc = terms[0]
    for t in terms[1:]:
        acc = acc + t
    return -acc if c < 0 else acc


def mulc_small(v, k: int, s: int, max_adds: int = 3):
    """`model.fixed.mulc(v, k, s)`; with shifts and adds when k has few one bits."""
    if bin(k).count("1") <= max_adds + 1:
        return (mul_const(v, k) + (1 << (s - 1))) >> s
    return mulc_const(v, k, s)


def bit_vector(values) -> int:
    """A bit vector constant, bit i = values[i]."""
    return sum(1 << i for i, v in enumerate(values) if v)


def signed_bits(lo: int, hi: int) -> int:
    """Width of a two's-complement value holding lo..hi."""
    b = 1
    while not (-(1 << (b - 1)) <= lo and hi < (1 << (b - 1))):
        b += 1
    return b


def layer4_offset(m, n, name: str) -> Signal:
    """A layer-4 neuron index ``n`` as its offset j from the layer's base (combinational)."""
    j = Signal(J_BITS, name=name)
    m.d.comb += j.eq(n - T.L4_BASE[0])
    return j


def fires(n, spikes):
    """Neuron ``n`` (an index, or -1: none) has a spike in the vector ``spikes``."""
    return (n >= 0) & bit_at(spikes, n[:NEURON_BITS])


WORD = 64                   # the Verilated model's machine word
WORD_BITS = WORD.bit_length() - 1     # log2(WORD)


def bit_at(vector, index):
    """Bit ``index`` of ``vector`` (an unsigned Value index; 0 past the end), as
    ``vector.bit_select(index, 1)``, but for a vector wider than a machine word read as a
    64-bit word picked by the index's high bits (an `Array`, 0 past its end), then a bit of it:
    about the same logic for synthesis, and no variable shift of the whole vector, which the
    Verilated model evaluates word by word every cycle."""
    index = Value.cast(index)
    if index.shape().signed:
        raise TypeError(f"bit_at: the index must be unsigned, not {index.shape()!r}")
    if len(vector) <= WORD:
        return vector.bit_select(index, 1)
    lo, hi = index[:WORD_BITS], index[WORD_BITS:]
    if not len(hi):
        return vector[:WORD].bit_select(lo, 1)
    words = [vector[k:k + WORD] for k in range(0, len(vector), WORD)]
    return Array(words)[hi].bit_select(lo, 1)
