"""Where the sequencer keeps the golden model's state (RAM) and its tables (ROM).

Every array of `model.state.State` that the tick changes (`model.state.DYNAMIC`) and the
variants' state H (`model.state.HOLD`) lives in a RAM region of its own, indexed as the golden
array: the arrays of `model.state.Field.items` by their first index fastest (``ase[j, m]`` at
``m * 36 + j``, ``n_in[n, i]`` at ``i * 100 + n``), so that a loop over j or n reads every
array at one index; the growth maps row by row (``map2[side, pair]`` at ``side * 6 + pair``).
The scratch arrays (`SCRATCH`: the tick's frame, receptor and neuron spikes) have regions too.
Each region has a zero word before it: an index of -1 (no neuron, no terminal) reads 0 there.
The tables are ROM regions built from `model.fixed`, `model.topology` and the
golden functions themselves, and the constants too wide for an immediate are ROM words
(`Layout.const`).

`Layout.state(ram)` rebuilds the golden state arrays from the RAM's words, and `Layout.diff`
says where they differ from `model.controller.GoldenController`'s, which is how the tests
compare the sequencer with the golden model.
"""

from __future__ import annotations

import numpy as np

from model import golden
from model import topology as T
from model.blocks import learning as protocol
from model.blocks.receptors import TURN_VALUE_MAX, orientation, turn_value
from model.blocks.selforg import PERMUTATIONS, movement_orders
from model.controller import golden_constants
from model.fixed import FixedParams
from model.frame import N_FRAME, N_SONARS
from model.state import DYNAMIC, FIELD, HOLD, Difference, diff

from . import isa
from .asm import Region

__all__ = ["Layout", "RAM_ARRAYS"]

N_MOVES = len(T.L5_NAMES)
# the tick's own values, not golden state: the frame's fields that the blocks read from RAM
# (the first five: `vetoed` is read by IN where it is used), the receptor spikes, the neuron
# spikes (each placed first, after the receptor phases, after the traces)
SCRATCH = {"frame": (None, (5,)), "rsp": ("rec_phase", (5,)),
           "spk": ("act", (T.N_NEURONS,))}


def _ram_arrays() -> dict[str, tuple]:
    out = {k: shape for k, (after, shape) in SCRATCH.items() if after is None}
    for f in [FIELD[k] for k in DYNAMIC] + [HOLD]:
        out[f.name] = f.shape
        out.update({k: shape for k, (after, shape) in SCRATCH.items() if after == f.name})
    return out


# RAM arrays: name -> golden shape (the layout's order): the golden state the tick changes
# (model.state.DYNAMIC), the variants' state H and the scratch
RAM_ARRAYS = _ram_arrays()


def _flat(name: str, shape: tuple, index: tuple) -> int:
    """Offset of a golden index in its region (see the module docstring)."""
    items = name in FIELD and FIELD[name].items
    return int(np.ravel_multi_index(index, shape, order="F" if items else "C"))


class Layout:
    """The memory map of one controller build (fixed parameters and seed)."""

    def __init__(self, *, fixed: FixedParams, seed: int):
        self.fixed = fixed
        self.seed = seed
        self.C = golden_constants(fixed)
        self.ram: dict[str, Region] = {}
        at = 0
        for name, shape in RAM_ARRAYS.items():
            at += 1                                 # the zero word before the region
            self.ram[name] = Region(name, at, int(np.prod(shape)))
            at += self.ram[name].depth
        self.ram_used = at
        self.whole_ram = Region("ram", 0, at)       # absolute addresses (indirect accesses)
        self.rom_words: list[int] = []
        self.rom: dict[str, Region] = {}
        self._consts: dict[int, int] = {}
        self._tables()

    # -- ROM -----------------------------------------------------------------------------------
    def _table(self, name: str, values) -> Region:
        values = [int(v) for v in values]
        r = Region(name, isa.ROM_BASE + len(self.rom_words), len(values))
        self.rom_words.extend(values)
        self.rom[name] = r
        return r

    def const(self, value: int) -> Region:
        """A ROM word holding value (shared by every use)."""
        value = int(value)
        if value not in self._consts:
            self._consts[value] = len(self.rom_words)
            self.rom_words.append(value)
        return Region(f"const_{value}", isa.ROM_BASE + self._consts[value], 1)

    def _tables(self) -> None:
        fx, C = self.fixed, self.C
        # receptor periods (model.golden.receptors.periods): orientation by (follow, sonar)
        self._table("orient_phase", [int(fx.orient_phase[orientation(s, f)])
                                     for f in (0, 1) for s in range(N_SONARS)])
        self._table("decision_phase", [int(p) for p in fx.decision_phase])
        # a terminal's spike: this tick's receptor spike (rsp) or last tick's gated output
        tables = T.static_tables()
        self._table("spk_addr", [self.ram["rsp"].base - 1 - src if src < 0
                                 else self.ram["spk_out"].base + src
                                 for src in tables["t_src"]])
        cls = tables["n_cls"]
        self._table("theta_m1", [int(fx.theta[c]) - 1 for c in cls])   # fire: theta - 1 < v
        self.reset_zero = not any(int(fx.reset[c]) for c in cls)   # the reset need not be read
        if not self.reset_zero:
            self._table("reset", [int(fx.reset[c]) for c in cls])
        # (13): the turn reward of the closest sonar, by (regime, follow, sonar); with
        # C.turn_from_start its value instead, and the reward of each value
        frame = np.zeros(N_FRAME, np.int64)
        values = [int(turn_value(s, f, regime, C.turn_ideal_toward, C.turn_ideal_away))
                  for regime in (-1, 0, 1) for f in (0, 1) for s in range(N_SONARS)]
        if C.turn_from_start:
            self._table("turn_value", values)
            self._table("value_reward", [int(golden.td.reward(protocol.LEFT, frame, v, C))
                                         for v in range(TURN_VALUE_MAX + 1)])
        else:
            self._table("turn_reward", [int(golden.td.reward(protocol.LEFT, frame, v, C))
                                        for v in values])
        orders = movement_orders(self.seed, away_first=bool(fx.away_first))
        self._table("order", orders)
        self._table("permutations", [m for perm in PERMUTATIONS for m in perm])
        self._table("bit", [1 << m for m in range(N_MOVES)])
        # the receptor-driven terminals (layer 1, decision) in one loop: their classes' (k, s)
        # at one shift per product, k << (S - s), which leaves mulc exact
        shared = range(T.T_L2)
        classes = [int(tables["t_cls"][k]) for k in shared]
        if not all(fx.facil[c] for c in classes):
            raise ValueError("the receptor-driven synapse classes must all be facilitating")
        self.shared_terminals = shared
        self.shared_shift = {}
        for col in ("rec", "in", "fac"):
            k, sh = getattr(fx, f"k_{col}"), getattr(fx, f"s_{col}")
            top = max(int(sh[c]) for c in classes)
            self.shared_shift[col] = top
            ks = [int(k[c]) << (top - int(sh[c])) for c in classes]
            if max(ks) >= 1 << 31:
                raise ValueError(f"k_{col} << (shift) leaves MUL's 32-bit operand: {max(ks)}")
            self._table(f"syn_k_{col}", ks)
        self._table("syn_use", [int(fx.use[c]) for c in classes])
        self._table("v_coef", [int(fx.v_coef[t, i]) for i in (0, 1) for t in range(fx.epochs)])

    # -- addresses -----------------------------------------------------------------------------
    def address(self, name: str, *index: int) -> int:
        shape = RAM_ARRAYS[name]
        if len(index) != len(shape) or not all(0 <= i < n for i, n in zip(index, shape)):
            raise ValueError(f"index {index} outside {name}{shape}")
        return self.ram[name].base + _flat(name, shape, index)

    def state(self, ram) -> dict[str, np.ndarray]:
        """The golden-shaped arrays held in ``ram`` (the RAM words from address 0, at least
        `ram_used` of them), scratch left out."""
        ram = np.asarray(ram, np.int64)
        out = {}
        for name, shape in RAM_ARRAYS.items():
            if name in SCRATCH:
                continue
            r = self.ram[name]
            items = name in FIELD and FIELD[name].items
            out[name] = ram[r.base:r.base + r.depth].reshape(shape, order="F" if items else "C")
        return out

    def diff(self, ram, state, hold) -> list[Difference]:
        """Where the arrays held in ``ram`` (`state`) differ from the golden ``state`` and
        variants' state ``hold`` (`model.state.diff`)."""
        held = self.state(ram)
        return diff(held, {**state._asdict(), "hold": hold}, tuple(held))
