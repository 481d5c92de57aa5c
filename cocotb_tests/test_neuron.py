# amaranth: UnusedElaboratable=no
"""MembraneUnit, GateInput and Layer5Input against `model.golden.neuron`.

One Verilator build: a test-only wrapper holds the three blocks side by side. The membrane gets
one extra class beyond the controller's (threshold MEM_MAX + 1, never reached) so that the
saturation at MEM_MAX is observable: with the real classes every saturated membrane fires
(theta < MEM_MAX) and is reset. Every output of every vector is compared; mismatches are
counted and must be 0."""

from __future__ import annotations

import dataclasses
import math
import random

import cocotb
import numpy as np
import pytest
from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import Out

from hdl.consts import bits_for
from hdl.neuron import GateInput, Layer5Input, MembraneUnit, input_bound
from hdl.verilated.cocotb_runner import Tb, loop, run_cocotb, stimulus_seed, stream
from model import golden
from model.controller import GoldenController
from model.fixed import ASE_BITS, MEM_MAX, ONE, derive

N_RANDOM = 4000
N_LOOP_CYCLES = 6000
N_HELPER = 2000
TAG_WIDTH = 8
MEM_OUT = ("mem__o_v", "mem__o_ref", "mem__o_fired", "mem__o_tag")


def membrane_fixed():
    """The controller's constants plus one never-firing class (theta = MEM_MAX + 1)."""
    fx = derive()
    return dataclasses.replace(fx, theta=np.append(fx.theta, MEM_MAX + 1),
                               reset=np.append(fx.reset, 0))


class NeuronBlocks(wiring.Component):
    """Test wrapper: the three neuron blocks with their ports forwarded (mem__*, gate__*, l5__*)."""

    def __init__(self):
        fx = membrane_fixed()
        self._membrane = MembraneUnit(fixed=fx, current_width=bits_for(input_bound(fx)),
                                      tag_width=TAG_WIDTH)
        self._gate = GateInput(fixed=fx)
        self._l5 = Layer5Input(fixed=fx)
        super().__init__({"mem": Out(self._membrane.signature),
                          "gate": Out(self._gate.signature), "l5": Out(self._l5.signature)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.membrane = self._membrane
        m.submodules.gate = self._gate
        m.submodules.l5 = self._l5
        wiring.connect(m, wiring.flipped(self.mem), self._membrane)
        wiring.connect(m, wiring.flipped(self.gate), self._gate)
        wiring.connect(m, wiring.flipped(self.l5), self._l5)
        return m


def tables():
    """The golden class table with the test class appended, and the golden constants."""
    ctrl = GoldenController()
    K = ctrl.class_table
    extra = K[0].copy()
    extra[8], extra[9] = MEM_MAX + 1, 0       # CLASS_COLUMNS: theta, reset
    return np.vstack([K, extra]), ctrl.consts


def golden_membrane(K, C, v, ref, I, c):
    nref = np.array([ref], np.int64)
    v2, fired = golden.neuron.step(v, nref, 0, I, c, K, C)
    return int(v2), int(nref[0]), int(fired)


def mem_vector(v, ref, I, c, tag):
    return {"mem__i_v": v, "mem__i_ref": ref, "mem__i_current": I, "mem__i_cls": c,
            "mem__i_tag": tag}


async def start(dut):
    tb = Tb(dut)
    for p in ("mem__i_valid", "gate__i_valid", "l5__i_valid"):
        tb.set(p, 0)
    await tb.start()
    return tb


def log_uniform(rng, hi):
    """0..hi, spread over every magnitude (hi up to 2^44)."""
    return min(hi, int(2 ** rng.uniform(0, math.log2(hi + 1))) - 1 + rng.randrange(2))


@cocotb.test()
async def membrane_corners_and_random(dut):
    tb = await start(dut)
    K, C = tables()
    n_cls = K.shape[0]
    i_max = input_bound(derive())
    refr = C.refractory
    rng = random.Random(stimulus_seed())
    cases = []
    for c in range(n_cls):
        theta, reset = int(K[c, 8]), int(K[c, 9])
        vs = {0, 1, reset, theta - 1, theta, theta + 1, MEM_MAX - 1, MEM_MAX}
        Is = {0, 1, theta, 40 * theta, i_max, i_max - 1, MEM_MAX, 41 * MEM_MAX}
        for v in vs:
            if not 0 <= v <= MEM_MAX:
                continue
            for I in Is | {v, v + 1, max(v - 1, 0)}:
                for ref in range(refr + 1):
                    if 0 <= I <= i_max:
                        cases.append((v, ref, I, c))
    n_corner = len(cases)
    for _ in range(N_RANDOM):
        c = rng.randrange(n_cls)
        theta = int(K[c, 8])
        r = rng.random()
        v = (rng.randrange(MEM_MAX + 1) if r < 0.3 else
             min(MEM_MAX, theta + rng.randrange(-theta // 20, theta // 20 + 1)) if r < 0.7 else
             log_uniform(rng, MEM_MAX))
        I = log_uniform(rng, i_max) if rng.random() < 0.7 else rng.randrange(i_max + 1)
        ref = 0 if rng.random() < 0.7 else rng.randrange(refr + 1)
        cases.append((v, ref, I, c))
    vectors, expected = [], []
    for i, (v, ref, I, c) in enumerate(cases):
        tag = i % (1 << TAG_WIDTH)
        vectors.append(mem_vector(v, ref, I, c, tag))
        expected.append(golden_membrane(K, C, v, ref, I, c) + (tag,))
    got = await stream(tb, vectors, outputs=MEM_OUT, latency=MembraneUnit.LATENCY,
                       in_valid="mem__i_valid", out_valid="mem__o_valid")
    bad = 0
    for i, (g, e) in enumerate(zip(got, expected)):
        if tuple(g[k] for k in MEM_OUT) != e:
            bad += 1
            if bad <= 10:
                dut._log.error(f"#{i}: in {cases[i]} rtl {g} golden {e}")
    fired = sum(e[2] for e in expected)
    dut._log.info(f"{len(cases)} membrane vectors ({n_corner} corner), {fired} spikes, "
                  f"{bad} mismatches")
    assert len(got) == len(expected) and bad == 0


@cocotb.test()
async def membrane_closed_loop(dut):
    """LATENCY interleaved neurons fed back through the unit: integration from rest, firing,
    refractory countdown, back-to-back spikes under strong input, saturation at MEM_MAX."""
    tb = await start(dut)
    K, C = tables()
    n_cls = K.shape[0]
    i_max = input_bound(derive())
    rng = random.Random(stimulus_seed() + 1)
    lat = MembraneUnit.LATENCY
    slots = [None] * lat
    expect = [None] * lat
    st = {"bad": 0, "n": 0, "spikes": 0, "saturated": 0, "refractory": 0, "made": 0}

    def new_neuron():
        k = st["made"]
        st["made"] += 1
        c = k % n_cls
        theta = int(K[c, 8])
        kind = (k // n_cls) % 4   # 0 constant near threshold, 1 strong, 2 random, 3 full scale
        level = {0: theta + theta // 8, 1: 20 * theta, 2: 0, 3: i_max}[kind]
        return {"cls": c, "kind": kind, "level": min(level, i_max), "state": (0, 0), "age": 0}

    def current(nrn):
        if nrn["kind"] == 2:
            return log_uniform(rng, min(i_max, 64 * int(K[nrn["cls"], 8])))
        return nrn["level"]

    def step(slot, n, out):
        nrn = slots[slot]
        if out is not None:
            got = tuple(out[k] for k in MEM_OUT)
            st["n"] += 1
            if got != expect[slot]:
                st["bad"] += 1
                if st["bad"] <= 10:
                    dut._log.error(f"slot {slot} step {n}: rtl {got} golden {expect[slot]}")
            st["spikes"] += got[2]
            st["saturated"] += got[0] == MEM_MAX
            st["refractory"] += got[1] > 0
            nrn["state"] = got[:2]
        if nrn is None or nrn["age"] >= 300:
            nrn = slots[slot] = new_neuron()
        v, ref = nrn["state"]
        I = current(nrn)
        tag = (slot + lat * n) % (1 << TAG_WIDTH)
        expect[slot] = golden_membrane(K, C, v, ref, I, nrn["cls"]) + (tag,)
        nrn["age"] += 1
        return mem_vector(v, ref, I, nrn["cls"], tag)

    n_out = await loop(tb, step, n_cycles=N_LOOP_CYCLES, outputs=MEM_OUT, latency=lat,
                       in_valid="mem__i_valid", out_valid="mem__o_valid")
    dut._log.info(f"{n_out} closed-loop membrane steps over {st['made']} neurons: "
                  f"{st['spikes']} spikes, {st['refractory']} refractory, "
                  f"{st['saturated']} at MEM_MAX, {st['bad']} mismatches")
    assert n_out == N_LOOP_CYCLES and st["n"] == N_LOOP_CYCLES
    assert st["spikes"] > 100 and st["saturated"] > 10 and st["refractory"] > 100
    assert st["bad"] == 0


@cocotb.test()
async def input_helpers(dut):
    """GateInput and Layer5Input, both streams at once: corners and random y, ASE."""
    tb = await start(dut)
    _, C = tables()
    rng = random.Random(stimulus_seed() + 2)
    ase_top = (1 << ASE_BITS) - 1
    ys = [0, 1, 2, ONE // 2, ONE - 2, ONE - 1]
    gate_y = ys + [rng.randrange(ONE) for _ in range(N_HELPER)]
    l5 = [(y, a) for y in ys for a in (0, 1, C.ase_init, C.ase_max, ase_top)]
    l5 += [(rng.randrange(ONE), rng.randrange(ase_top + 1)) for _ in range(N_HELPER)]
    n = max(len(gate_y), len(l5))
    gate_y += [None] * (n - len(gate_y))
    l5 += [None] * (n - len(l5))

    from cocotb.triggers import FallingEdge
    got_gate, got_l5 = [], []
    lat_g, lat_l = GateInput.LATENCY, Layer5Input.LATENCY
    for t in range(n + max(lat_g, lat_l) + 1):
        await FallingEdge(dut.clk)
        if tb.get("gate__o_valid"):
            got_gate.append((t, tb.get("gate__o_current")))
        if tb.get("l5__o_valid"):
            got_l5.append((t, tb.get("l5__o_current")))
        g = gate_y[t] if t < n else None
        tb.set("gate__i_valid", g is not None)
        if g is not None:
            tb.set("gate__i_y", g)
        p = l5[t] if t < n else None
        tb.set("l5__i_valid", p is not None)
        if p is not None:
            tb.set("l5__i_y", p[0])
            tb.set("l5__i_ase", p[1])
    exp_gate = [(t + lat_g, int(golden.neuron.input_from_gate(y, C)))
                for t, y in enumerate(gate_y) if y is not None]
    exp_l5 = [(t + lat_l, int(golden.neuron.input_l5(y, a, C)))
              for t, ya in enumerate(l5) if ya is not None for y, a in [ya]]
    bad = 0
    for name, got, exp in (("gate", got_gate, exp_gate), ("l5", got_l5, exp_l5)):
        assert len(got) == len(exp), f"{name}: {len(exp)} inputs, {len(got)} outputs"
        for i, (g, e) in enumerate(zip(got, exp)):
            if g != e:
                bad += 1
                if bad <= 10:
                    dut._log.error(f"{name} #{i}: rtl (cycle, I) {g} golden {e}")
    dut._log.info(f"{len(exp_gate)} gate + {len(exp_l5)} layer-5 vectors, {bad} mismatches")
    assert bad == 0


def test_neuron_blocks():
    run_cocotb(NeuronBlocks(), name="neuron_blocks", test_module="cocotb_tests.test_neuron",
               min_tests=3)


def test_neuron_parameters():
    fx = derive()
    with pytest.raises(TypeError, match="FixedParams"):
        MembraneUnit(fixed=fx.theta)
    with pytest.raises(ValueError, match="current_width"):
        MembraneUnit(fixed=fx, current_width=0)
    with pytest.raises(ValueError, match="k_leak"):
        MembraneUnit(fixed=dataclasses.replace(fx, k_leak=1 << fx.s_leak))
    with pytest.raises(ValueError, match="s_leak <= 36, not 37"):
        MembraneUnit(fixed=dataclasses.replace(fx, s_leak=37))
    # the default current port holds the largest current the topology can form
    assert len(MembraneUnit(fixed=fx).i_current) == bits_for(input_bound(fx))
