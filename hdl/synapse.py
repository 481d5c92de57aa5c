"""Synapse terminal update: Tsodyks-Markram kinetics (4)-(6) with facilitation (7).

Bit-exact `model.golden.synapse.step`, fully pipelined: one terminal update accepted per cycle,
result `LATENCY` cycles later.
"""

from __future__ import annotations

from amaranth.hdl import Module, Mux, Signal, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from model.fixed import F_SYN, ONE, FixedParams

from .consts import ClassedUnit, ShiftColumn, check_fixed, class_column, dsp_mul, rom, round_shift

__all__ = ["SynapseUnit"]

X_BITS = F_SYN + 1      # x: UQ1.26, x = ONE at rest
Y_BITS = F_SYN          # y: UQ0.26
U_BITS = F_SYN          # U1: UQ0.26
HALF = 1 << (F_SYN - 1)


class SynapseUnit(ClassedUnit, wiring.Component):
    """One synapse-terminal Euler step per cycle, exactly `model.golden.synapse.step`.

    x' = x + mulc(z, k_rec, s_rec) - rel              z = ONE - x - y            (4), (6)
    y' = y - mulc(y, k_in, s_in) + rel                rel = (U x + HALF) >> 26    (5)
    U' = U - mulc(U, k_fac, s_fac) + fac              fac = (U_SE (ONE - U) + HALF) >> 26   (7)

    with U = U1 for a facilitating class, U_SE otherwise (then U1 passes unchanged), and rel, fac
    only on a spike. The per-class constants (k, s) come from `fixed` (`model.golden.CLASS_COLUMNS`);
    their shifts s differ per class, so each product is followed by a fixed shift and a small
    variable one (`hdl.consts.round_shift`): the result is the exact integer (v k + 2^(s-1)) >> s.

    Each product takes two DSP blocks (18 bits of its narrower operand, the rest as shift-adds:
    `hdl.consts.dsp_mul`); U_SE (ONE - U1) uses a facilitating class's U_SE only (22 bits here).

    Pipeline (`LATENCY` = 4): 1 class look-up, z, ONE - U, U mux; 2 the five products; 3 rounding
    shifts and spike masks; 4 the three sums. A vector presented with ``i_valid`` in cycle t
    appears with ``o_valid`` in cycle t + 4. There is no stall: results cannot be held back.

    Precondition (the golden model's invariant, kept by the update itself): 0 <= x, y, U and
    x + y <= ONE; ``i_cls`` < the number of classes.

    Parameters
    ----------
    fixed : FixedParams
        `model.fixed.derive(params)`; supplies the per-class table.
    tag_width : int
        Width of an opaque tag carried alongside each update (e.g. the terminal address for the
        write-back); 0 for none.

    Members
    -------
    i_valid : In(1)
        An update is presented this cycle.
    i_x : In(27)
        x, UQ1.26.
    i_y : In(26)
        y, UQ0.26.
    i_u : In(26)
        U1, UQ0.26 (ignored for a depressing class).
    i_sp : In(1)
        The presynaptic spike of this tick.
    i_cls : In(bits_for(n_classes - 1))
        Synapse class id (index into `model.params.SYNAPSE_CLASS_NAMES`).
    i_tag : In(tag_width)
        Present only if tag_width > 0.
    o_valid : Out(1)
        ``i_valid`` delayed by `LATENCY`.
    o_x, o_y, o_u : Out(27), Out(26), Out(26)
        The updated state.
    o_tag : Out(tag_width)
        ``i_tag`` delayed by `LATENCY` (only if tag_width > 0).
    """

    LATENCY = 4

    def __init__(self, *, fixed: FixedParams, tag_width: int = 0):
        check_fixed(fixed)
        if isinstance(tag_width, bool) or not isinstance(tag_width, int) or tag_width < 0:
            raise ValueError(f"tag_width must be a non-negative integer, not {tag_width!r}")
        self._fixed = fixed
        self._tag_width = tag_width
        col = lambda name: class_column(fixed, name)  # noqa: E731
        self._facil = tuple(bool(f) for f in col("facil"))
        self._use = col("use")
        # U_SE as the factor of fac: only a facilitating class's (fac is masked otherwise), so
        # the product's operand is as wide as the widest facilitating U_SE
        self._use_fac = tuple(u if f else 0 for u, f in zip(self._use, self._facil))
        self._n_classes = len(self._use)
        for c, u in enumerate(self._use):
            if not 0 <= u < ONE:
                # u_se = 1.0 would let y reach ONE, outside y's UQ0.26 (x = ONE, a spike)
                raise ValueError(f"SynapseUnit: class {c} has U_SE = {u}/{ONE}; the UQ0.26 y and U "
                                 f"formats need U_SE < 1")
        self._rec = ShiftColumn(col("k_rec"), col("s_rec"))
        self._in = ShiftColumn(col("k_in"), col("s_in"))
        self._fac = ShiftColumn(col("k_fac"), col("s_fac"), used=self._facil)
        members = {
            "i_valid": In(1), "i_x": In(X_BITS), "i_y": In(Y_BITS), "i_u": In(U_BITS),
            "i_sp": In(1), "i_cls": In(self.cls_bits),
            "o_valid": Out(1), "o_x": Out(X_BITS), "o_y": Out(Y_BITS), "o_u": Out(U_BITS),
        }
        members.update(self.tag_members())
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        n_tag = self._tag_width

        # -- stage 1: class constants, z, ONE - U, U (U1 or U_SE) ------------------------------
        k_rec = rom(m, self.i_cls, self._rec.k, name="k_rec")
        sh_rec = rom(m, self.i_cls, self._rec.sh, name="sh_rec", width=self._rec.sh_bits)
        k_in = rom(m, self.i_cls, self._in.k, name="k_in")
        sh_in = rom(m, self.i_cls, self._in.sh, name="sh_in", width=self._in.sh_bits)
        k_fac = rom(m, self.i_cls, self._fac.k, name="k_fac")
        sh_fac = rom(m, self.i_cls, self._fac.sh, name="sh_fac", width=self._fac.sh_bits)
        facil = rom(m, self.i_cls, [int(f) for f in self._facil], name="facil", width=1)
        use = rom(m, self.i_cls, self._use, name="use", width=U_BITS)
        use_fac = rom(m, self.i_cls, self._use_fac, name="use_fac")

        s1 = {n: Signal(unsigned(w), name=f"s1_{n}") for n, w in (
            ("valid", 1), ("x", X_BITS), ("y", Y_BITS), ("u", U_BITS), ("sp", 1), ("tag", n_tag),
            ("z", X_BITS), ("u_eff", U_BITS), ("one_minus_u", X_BITS),
            ("use_fac", len(use_fac)),
            ("facil", 1), ("k_rec", self._rec.k_bits), ("sh_rec", self._rec.sh_bits),
            ("k_in", self._in.k_bits), ("sh_in", self._in.sh_bits),
            ("k_fac", self._fac.k_bits), ("sh_fac", self._fac.sh_bits))}
        m.d.sync += [
            s1["valid"].eq(self.i_valid), s1["x"].eq(self.i_x), s1["y"].eq(self.i_y),
            s1["u"].eq(self.i_u), s1["sp"].eq(self.i_sp),
            s1["z"].eq(ONE - self.i_x - self.i_y),                       # z = 1 - x - y
            s1["u_eff"].eq(Mux(facil, self.i_u, use)),                   # U1 replaces U_SE (7)
            s1["one_minus_u"].eq(ONE - self.i_u), s1["use_fac"].eq(use_fac),
            s1["facil"].eq(facil),
            s1["k_rec"].eq(k_rec), s1["sh_rec"].eq(sh_rec), s1["k_in"].eq(k_in),
            s1["sh_in"].eq(sh_in), s1["k_fac"].eq(k_fac), s1["sh_fac"].eq(sh_fac),
        ]
        if n_tag:
            m.d.sync += s1["tag"].eq(self.i_tag)

        # -- stage 2: the five products, two DSP blocks each (`hdl.consts.dsp_mul`) -----------
        p_rec = dsp_mul(m, s1["z"], s1["k_rec"], name="p_rec")             # z k_rec
        p_in = dsp_mul(m, s1["y"], s1["k_in"], name="p_in")                 # y k_in
        p_rel = dsp_mul(m, s1["x"], s1["u_eff"], name="p_rel")             # U x
        p_fac = dsp_mul(m, s1["one_minus_u"], s1["use_fac"], name="p_fac")  # U_SE (ONE - U1)
        p_dec = dsp_mul(m, s1["u"], s1["k_fac"], name="p_dec")             # U1 k_fac
        s2 = {n: Signal(unsigned(w), name=f"s2_{n}") for n, w in (
            ("valid", 1), ("x", X_BITS), ("y", Y_BITS), ("u", U_BITS), ("sp", 1), ("tag", n_tag),
            ("facil", 1), ("sh_rec", self._rec.sh_bits), ("sh_in", self._in.sh_bits),
            ("sh_fac", self._fac.sh_bits), ("p_rec", len(p_rec)), ("p_in", len(p_in)),
            ("p_rel", len(p_rel)), ("p_fac", len(p_fac)), ("p_dec", len(p_dec)))}
        for n in ("valid", "x", "y", "u", "sp", "facil", "sh_rec", "sh_in", "sh_fac"):
            m.d.sync += s2[n].eq(s1[n])
        if n_tag:
            m.d.sync += s2["tag"].eq(s1["tag"])
        m.d.sync += [s2["p_rec"].eq(p_rec), s2["p_in"].eq(p_in), s2["p_rel"].eq(p_rel),
                     s2["p_fac"].eq(p_fac), s2["p_dec"].eq(p_dec)]

        # -- stage 3: rounding shifts, spike and facilitation masks ----------------------------
        rec = round_shift(s2["p_rec"], s2["sh_rec"], self._rec.base)        # z / tau_rec
        y_in = round_shift(s2["p_in"], s2["sh_in"], self._in.base)          # y / tau_in
        u_dec = round_shift(s2["p_dec"], s2["sh_fac"], self._fac.base)      # U1 / tau_facil
        rel = (s2["p_rel"] + HALF) >> F_SYN                                 # U x sp
        fac = (s2["p_fac"] + HALF) >> F_SYN                                 # U_SE (1 - U1) sp
        s3 = {n: Signal(unsigned(w), name=f"s3_{n}") for n, w in (
            ("valid", 1), ("x", X_BITS), ("y", Y_BITS), ("u", U_BITS), ("tag", n_tag),
            ("rec", X_BITS), ("y_in", Y_BITS), ("rel", X_BITS), ("fac", X_BITS),
            ("u_dec", U_BITS))}
        for n in ("valid", "x", "y", "u"):
            m.d.sync += s3[n].eq(s2[n])
        if n_tag:
            m.d.sync += s3["tag"].eq(s2["tag"])
        m.d.sync += [
            s3["rec"].eq(rec), s3["y_in"].eq(y_in),
            s3["rel"].eq(Mux(s2["sp"], rel, 0)),
            s3["fac"].eq(Mux(s2["sp"] & s2["facil"], fac, 0)),
            s3["u_dec"].eq(Mux(s2["facil"], u_dec, 0)),
        ]

        # -- stage 4: the new state ------------------------------------------------------------
        m.d.sync += [
            self.o_valid.eq(s3["valid"]),
            self.o_x.eq(s3["x"] + s3["rec"] - s3["rel"]),
            self.o_y.eq(s3["y"] - s3["y_in"] + s3["rel"]),
            self.o_u.eq(s3["u"] - s3["u_dec"] + s3["fac"]),
        ]
        if n_tag:
            m.d.sync += self.o_tag.eq(s3["tag"])
        return m
