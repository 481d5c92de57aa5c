"""LIF membrane update (1)-(3) and the input-current helpers, bit-exact `model.golden.neuron`.

The membrane u is UQ7.30 (`MEM_BITS` = 37) in units of R_in x ASE of the neuron's class
(`model.fixed`). The input current I is formed outside the `MembraneUnit` as a sum of
`input_from_y` (a shift), `GateInput` and `Layer5Input` terms; `input_bound(fixed)` is the
largest sum the topology can form and sizes the ``i_current`` port.
"""

from __future__ import annotations

from amaranth.hdl import Const, Module, Mux, Signal, Value, signed
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model import topology as T
from model.fixed import (ASE_BITS, F_SYN, L5_PRODUCT_SHIFT, MEM_BITS, MEM_MAX, ONE, Y_TO_MEM,
                         FixedParams, mulc)

from .consts import (DSP_WIDTH, ClassedUnit, bits_for, check_fixed, class_column, dsp_mul,
                     mulc_const, rom, shift_add_mul)

__all__ = ["MembraneUnit", "GateInput", "Layer5Input", "input_from_y", "input_bound",
           "gate_input_max", "l5_input_max"]

Y_BITS = F_SYN


def input_from_y(y: Value) -> Value:
    """`model.golden.neuron.input_from_y`: a synapse of the neuron's own class, y << 4."""
    return y << Y_TO_MEM


def gate_input_max(fixed: FixedParams) -> int:
    return mulc((ONE - 1) << Y_TO_MEM, fixed.k_gate, fixed.s_gate)


def l5_input_max(fixed: FixedParams) -> int:
    return ((ONE - 1) * fixed.ase_max + (1 << (L5_PRODUCT_SHIFT - 1))) >> L5_PRODUCT_SHIFT


def input_bound(fixed: FixedParams, *, n_l5_inputs: int = T.N_L4) -> int:
    """The largest input current the kernel's topology can form (`model.kernel`):
    two own-class synapses (layers 1-3), own class + gate (layer 4), or n_l5_inputs layer-4
    connections at ASE_max (layer 5)."""
    check_fixed(fixed)
    y_max = (ONE - 1) << Y_TO_MEM
    return max(2 * y_max, y_max + gate_input_max(fixed), n_l5_inputs * l5_input_max(fixed))


class MembraneUnit(ClassedUnit, wiring.Component):
    """One LIF membrane Euler step per cycle, exactly `model.golden.neuron.step`.

    refractory (r > 0):   u' = reset[c], r' = r - 1, no spike
    otherwise:            u' = min(u + mulc(I - u, k_leak, s_leak), MEM_MAX)        (1)
                          u' >= theta[c]: spike, u' = reset[c], r' = refractory     (2), (3)

    I - u is signed; its product with k_leak is exact, in two parts: d_lo k_leak (d_lo the low
    LO = 36 bits of I - u, unsigned, on two DSP blocks: `hdl.consts.dsp_mul`) and d_hi k_leak
    (the signed top bits, as shift-adds: `hdl.consts.shift_add_mul`). As 2^LO is a multiple of
    2^s_leak, mulc(I - u) = ((d_lo k + 2^(s-1)) >> s) + (d_hi k << (LO - s)) exactly, and no
    value of the unit is wider than 64 bits, so the Verilated model evaluates it in machine
    words (a single 65-bit product would be multi-word arithmetic, repeated for every bit of its
    sign extension). Since k_leak < 2^s_leak, u' >= 0 for every u >= 0 and I >= 0, so only the
    upper bound saturates (as in the golden model).

    Pipeline (`LATENCY` = 3): 1 class look-up (theta, reset), I - u, r > 0; 2 the product;
    3 rounding, saturation, threshold and refractory select. ``i_valid`` in cycle t gives
    ``o_valid`` in cycle t + 3; one neuron per cycle, no stall.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`: k_leak, s_leak, refractory, theta/reset per class.
    current_width : int or None
        Width of ``i_current``; default ``bits_for(input_bound(fixed))``.
    tag_width : int
        Width of an opaque tag carried alongside (e.g. the neuron index); 0 for none.

    Members
    -------
    i_valid : In(1)
    i_v : In(MEM_BITS)
        Membrane u, UQ7.30.
    i_ref : In(bits_for(refractory))
        Refractory ticks left.
    i_cls : In(bits_for(n_classes - 1))
        The neuron's class (the class its membrane is normalised by).
    i_current : In(current_width)
        Input current I, UQ(current_width - 30).30 in the same units as u.
    i_tag : In(tag_width)
        Only if tag_width > 0.
    o_valid : Out(1)
    o_v : Out(MEM_BITS)
    o_ref : Out(bits_for(refractory))
    o_fired : Out(1)
    o_tag : Out(tag_width)
        Only if tag_width > 0.
    """

    LATENCY = 3

    def __init__(self, *, fixed: FixedParams, current_width: int | None = None,
                 tag_width: int = 0):
        check_fixed(fixed)
        if current_width is None:
            current_width = bits_for(input_bound(fixed))
        for name, v in (("current_width", current_width), ("tag_width", tag_width)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be a non-negative integer, not {v!r}")
        if current_width < 1:
            raise ValueError(f"current_width must be at least 1, not {current_width!r}")
        if not 0 < fixed.k_leak < (1 << fixed.s_leak):
            raise ValueError(f"MembraneUnit needs 0 < k_leak / 2^s_leak < 1 (tau_mem > 1 tick), "
                             f"not k_leak={fixed.k_leak}, s_leak={fixed.s_leak}")
        self._d_width = max(current_width, MEM_BITS) + 1                      # I - u, signed
        # I - u splits at bit LO: its low LO bits on two DSP blocks, the rest as shift-adds
        self._lo_bits = min(2 * DSP_WIDTH, self._d_width - 1)
        if fixed.s_leak > self._lo_bits:
            raise ValueError(f"MembraneUnit needs s_leak <= {self._lo_bits}, not {fixed.s_leak}")
        self._fixed = fixed
        self._current_width = current_width
        self._tag_width = tag_width
        self._theta = class_column(fixed, "theta")
        self._reset = class_column(fixed, "reset")
        for c, r in enumerate(self._reset):
            if not 0 <= r <= MEM_MAX:
                raise ValueError(f"MembraneUnit: reset of class {c} ({r}) is outside UQ7.30")
        self._n_classes = len(self._theta)
        members = {
            "i_valid": In(1), "i_v": In(MEM_BITS), "i_ref": In(self.ref_bits),
            "i_cls": In(self.cls_bits), "i_current": In(current_width),
            "o_valid": Out(1), "o_v": Out(MEM_BITS), "o_ref": Out(self.ref_bits),
            "o_fired": Out(1),
        }
        members.update(self.tag_members())
        super().__init__(members)

    @property
    def current_width(self) -> int:
        return self._current_width

    @property
    def ref_bits(self) -> int:
        return bits_for(self._fixed.refractory)

    def elaborate(self, platform):
        m = Module()
        fx = self._fixed
        n_tag = self._tag_width

        # -- stage 1: class constants, I - u, refractory ---------------------------------------
        theta = rom(m, self.i_cls, self._theta, name="theta")
        reset = rom(m, self.i_cls, self._reset, name="reset", width=MEM_BITS)
        s1_valid = Signal(name="s1_valid")
        s1_v = Signal(MEM_BITS, name="s1_v")
        s1_d = Signal(signed(self._d_width), name="s1_d")
        s1_refr = Signal(name="s1_refr")
        s1_ref = Signal(self.ref_bits, name="s1_ref")
        s1_theta = Signal(len(theta), name="s1_theta")
        s1_reset = Signal(MEM_BITS, name="s1_reset")
        s1_tag = Signal(n_tag, name="s1_tag")
        m.d.sync += [
            s1_valid.eq(self.i_valid), s1_v.eq(self.i_v),
            s1_d.eq(self.i_current - self.i_v),                                 # I - u
            s1_refr.eq(self.i_ref != 0), s1_ref.eq(self.i_ref),
            s1_theta.eq(theta), s1_reset.eq(reset),
        ]
        if n_tag:
            m.d.sync += s1_tag.eq(self.i_tag)

        # -- stage 2: (I - u) k_leak as d_lo k + d_hi k 2^LO, d_lo the low LO bits of I - u ----
        lo = self._lo_bits
        p_lo = dsp_mul(m, s1_d.as_unsigned()[:lo], fx.k_leak, name="leak")
        p_hi = shift_add_mul(m, s1_d[lo:].as_signed(), Const(fx.k_leak), name="leak_a")
        s2_valid = Signal(name="s2_valid")
        s2_v = Signal(MEM_BITS, name="s2_v")
        s2_lo = Signal(len(p_lo), name="s2_lo")
        s2_hi = Signal(signed(len(p_hi)), name="s2_hi")
        s2_refr = Signal(name="s2_refr")
        s2_ref = Signal(self.ref_bits, name="s2_ref")
        s2_theta = Signal(len(theta), name="s2_theta")
        s2_reset = Signal(MEM_BITS, name="s2_reset")
        s2_tag = Signal(n_tag, name="s2_tag")
        m.d.sync += [s2_valid.eq(s1_valid), s2_v.eq(s1_v), s2_lo.eq(p_lo), s2_hi.eq(p_hi),
                     s2_refr.eq(s1_refr),
                     s2_ref.eq(s1_ref), s2_theta.eq(s1_theta), s2_reset.eq(s1_reset)]
        if n_tag:
            m.d.sync += s2_tag.eq(s1_tag)

        # -- stage 3: round, saturate, threshold, refractory -----------------------------------
        # mulc(I - u, k, s) (1): 2^LO is a multiple of 2^s, so the high part needs no rounding
        leak = (s2_hi << (lo - fx.s_leak)) + ((s2_lo + (1 << (fx.s_leak - 1))) >> fx.s_leak)
        v_new = Signal(signed(len(leak) + 2), name="v_new")
        m.d.comb += v_new.eq(s2_v + leak)
        v_sat = Signal(MEM_BITS, name="v_sat")                       # >= 0 (see docstring)
        m.d.comb += v_sat.eq(Mux(v_new > MEM_MAX, MEM_MAX, v_new))
        fire = Signal(name="fire")
        m.d.comb += fire.eq(~s2_refr & (v_sat >= s2_theta))
        m.d.sync += [
            self.o_valid.eq(s2_valid),
            self.o_v.eq(Mux(s2_refr | fire, s2_reset, v_sat)),
            self.o_ref.eq(Mux(s2_refr, s2_ref - 1, Mux(fire, fx.refractory, s2_ref))),
            self.o_fired.eq(fire),
        ]
        if n_tag:
            m.d.sync += self.o_tag.eq(s2_tag)
        return m


class GateInput(wiring.Component):
    """`model.golden.neuron.input_from_gate`: mulc(y << 4, k_gate, s_gate), the decision gate
    into a layer-4 neuron scaled by ASE_gate / ASE_layer4. `LATENCY` = 2 (product, rounding).
    The product is (y k_gate) << 4 on one DSP block (y's low 18 bits; `hdl.consts.dsp_mul`).

    Members
    -------
    i_valid : In(1)
    i_y : In(26)
        y of the gate terminal, UQ0.26.
    o_valid : Out(1)
    o_current : Out(bits_for(gate_input_max(fixed)))
        UQ.30 current in units of R x ASE_layer4.
    """

    LATENCY = 2

    def __init__(self, *, fixed: FixedParams):
        check_fixed(fixed)
        self._fixed = fixed
        super().__init__({"i_valid": In(1), "i_y": In(Y_BITS),
                          "o_valid": Out(1), "o_current": Out(bits_for(gate_input_max(fixed)))})

    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    def elaborate(self, platform):
        m = Module()
        fx = self._fixed
        prod = dsp_mul(m, self.i_y, fx.k_gate, name="y_gate", a_bits=DSP_WIDTH) << Y_TO_MEM
        s1_valid = Signal(name="s1_valid")
        s1_p = Signal(len(prod), name="s1_p")
        m.d.sync += [s1_valid.eq(self.i_valid), s1_p.eq(prod)]
        m.d.sync += [self.o_valid.eq(s1_valid),
                     self.o_current.eq((s1_p + (1 << (fx.s_gate - 1))) >> fx.s_gate)]
        return m


class Layer5Input(wiring.Component):
    """`model.golden.neuron.input_l5`: (y ASE + 2^11) >> 12, a layer 4 -> layer 5 connection
    (UQ0.26 x UQ8.16 -> UQ.30 in units of R x 1 nA). `LATENCY` = 2 (product, rounding).
    The product takes two DSP blocks (ASE's top 18 bits; `hdl.consts.dsp_mul`).

    Members
    -------
    i_valid : In(1)
    i_y : In(26)
        y of the layer-5 terminal, UQ0.26.
    i_ase : In(ASE_BITS)
        The learned efficacy, UQ8.16 nA.
    o_valid : Out(1)
    o_current : Out(bits_for(l5_input_max(fixed) with ASE = 2^24 - 1))
    """

    LATENCY = 2

    def __init__(self, *, fixed: FixedParams):
        check_fixed(fixed)
        self._fixed = fixed
        full = ((ONE - 1) * ((1 << ASE_BITS) - 1) + (1 << (L5_PRODUCT_SHIFT - 1))) >> L5_PRODUCT_SHIFT
        super().__init__({"i_valid": In(1), "i_y": In(Y_BITS), "i_ase": In(ASE_BITS),
                          "o_valid": Out(1), "o_current": Out(bits_for(full))})

    @property
    def fixed(self) -> FixedParams:
        return self._fixed

    def elaborate(self, platform):
        m = Module()
        prod = dsp_mul(m, self.i_y, self.i_ase, name="y_ase")
        s1_valid = Signal(name="s1_valid")
        s1_p = Signal(len(prod), name="s1_p")
        m.d.sync += [s1_valid.eq(self.i_valid), s1_p.eq(prod)]
        m.d.sync += [self.o_valid.eq(s1_valid),
                     self.o_current.eq(mulc_const(s1_p, 1, L5_PRODUCT_SHIFT))]
        return m
