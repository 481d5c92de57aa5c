"""The lane controller's state in a cocotb simulation beside the golden model's, in one layout:
`Direct` reads every state variable straight from the Verilated model's memories and registers,
`readback_all` the regions through the readback port; `golden_state` is the golden model's state
flattened the same way, and `same` / `compare` say whether and where two such states differ.
`encode` gives the sensor frame whose golden encoding is a hardware frame. Used by the
controller's regression (`cocotb_tests.test_controller`) and by `make bench-hdl`
(`hdl.lane_efficiency`).
"""

from __future__ import annotations

import functools

import numpy as np

from hdl.controller import INDEX_BITS, RB_LATENCY, REGIONS, TID, term_info
from model import topology as T
from model.controller import GoldenController
from model.fixed import ONE
from model.frame import SensorFrame
from model.state import DYNAMIC as FIELDS     # compared after every (full) tick
from model.state import STATIC, diff           # compared through the readback port

from .build import CLOCK_BITS
from .cocotb_runner import Tb

__all__ = ["FIELDS", "STATIC", "golden_state", "encode", "Direct", "readback_all",
           "same", "compare"]


def golden_state(g: GoldenController) -> dict[str, np.ndarray]:
    """The golden model's state in the layout of `Direct.read`: FIELDS and STATIC flattened,
    the clock modulo 2 ** CLOCK_BITS, the variants' state H as ``hold``."""
    S = g.state
    out = {k: np.asarray(getattr(S, k)).reshape(-1).astype(np.int64) for k in FIELDS + STATIC
           if k != "clock"}
    out["clock"] = np.array([int(S.clock[0]) % (1 << CLOCK_BITS)], np.int64)
    out["hold"] = np.array(g.hold, np.int64)
    return out


def encode(g: GoldenController, mm, sonar: int, follow: int) -> SensorFrame:
    """The SensorFrame whose golden encoding is the hardware's frame (distances clamped)."""
    frame = SensorFrame(*(d / 1000.0 for d in mm), sonar, follow)
    enc = g.encode(frame)
    assert list(enc) == [min(d, g.fixed.d_max_mm) for d in mm] + [sonar, follow, 0], (mm, enc)
    return frame


@functools.cache
def _weights(w: int) -> np.ndarray:
    return np.int64(1) << np.arange(w, dtype=np.int64)


def _fields(bits: str, count: int, signed: bool) -> np.ndarray:
    """A vector's binary string (MSB first, as the simulator gives it) as ``count`` equal
    fields, field 0 in the least significant bits."""
    b = np.frombuffer(bits.encode(), np.uint8)[::-1] - ord("0")
    w = len(b) // count
    assert w * count == len(b), (len(b), count)
    v = b.astype(np.int64) if w == 1 else b.reshape(count, w) @ _weights(w)
    if signed:
        v -= (v >> (w - 1)) << w
    return v


def _wide(handle) -> int:
    """A word wider than get_signal_val_long's 32 bits, unsigned."""
    return int(handle.get_signal_val_binstr(), 2)


class Direct:
    """Every state variable straight from the simulator, no clock cycles: the memories element by
    element (the per-lane banks put back into golden index order through the slot maps), the
    registers as the flat vectors Amaranth emits (names: docs/hardware.md; each in the block
    that holds it, `OWNER`). Uses cocotb's raw simulator handles (``_handle``): the public
    ``.value`` costs several times more per element. A full read (`read`) takes the live slots of
    the memories it needs (the banks of `BANKED`, t_slot, connection_slot_of) and unpacks the
    registers with numpy."""

    REGISTERS = ("spk_out", "n_live", "t_live", "active", "map2", "map3", "cnt2", "cnt3",
                 "l5_conn", "complete", "epoch", "cut", "ep_run", "ep_j", "ep_m", "ep_t",
                 "ep_chg", "ep_l1", "motor_latch", "motor_win", "motor_fired", "clock",
                 "t_count", "n_count")
    BANKED = ("tx", "ty", "tu", "nv", "nref", "act", "nw", "ase")   # read by `read`, per lane
    PACKED = {"r_prev": False, "v_prev": True}    # 3 values per word (signed?)
    BANKS = BANKED + ("ti",)                      # ti: checked by `stale_copies`
    MAPS = ("t_slot", "connection_slot_of")
    HOLD = ("hold_winner", "hold_ticks", "hold_regime", "hold_out", "hold_value")
    # the submodule of the controller's core (`hdl.lane`) that holds each register; the
    # memories are all in MEMORIES
    MEMORIES = "memories"
    OWNER = {**dict.fromkeys(("spk_out", "active"), "activity"),
             **dict.fromkeys(("n_live", "t_live", "map2", "map3", "cnt2", "cnt3", "l5_conn",
                              "t_count", "n_count", "c_count"), "growth"),
             **dict.fromkeys(("complete", "epoch", "cut", "ep_run", "ep_j", "ep_m", "ep_t",
                              "ep_chg", "ep_l1") + HOLD, "episode"),
             **dict.fromkeys(("motor_latch", "motor_win", "motor_fired"), "motor_step"),
             "clock": "sequencer"}

    @classmethod
    def owner(cls, name: str) -> str:
        """The submodule of the core that holds register or memory ``name``."""
        return cls.OWNER.get(name, cls.MEMORIES)

    @classmethod
    def locate(cls, core, name: str):
        """The simulator handle of register or memory ``name`` below ``core`` (the dut's)."""
        where = cls.owner(name)
        return getattr(getattr(core, where) if where else core, name)

    @staticmethod
    def copies_of(lanes: int) -> dict[str, str]:
        """The neuron and layer-5 passes' copies of y: copy (r, b) must equal ty_b."""
        return {f"y{r}_{b}": f"ty_{b}" for r in range(2 * lanes) for b in range(lanes)}

    @classmethod
    def signals(cls, lanes: int, extra=()) -> dict[str, tuple[str, ...]]:
        """What `Direct` reads (and ``extra``), by submodule (`run_cocotb`'s ``public``): the
        banks of every lane, y's copies, the packed and map memories, the registers."""
        banks = [f"{k}_{b}" for k in cls.BANKS for b in range(lanes)]
        names = (tuple(banks) + tuple(cls.copies_of(lanes)) + tuple(cls.PACKED) + cls.MAPS
                 + cls.REGISTERS + cls.HOLD + tuple(extra))
        out: dict[str, tuple[str, ...]] = {}
        for k in names:
            where = "core" + (f".{cls.owner(k)}" if cls.owner(k) else "")
            out[where] = out.get(where, ()) + (k,)
        return {**out, "core.receptors": ("phase",)}

    def __init__(self, dut, lanes: int, hold: bool):
        core = dut.core
        self.lanes = P = lanes
        depth = {"t": -(-T.N_TERMINALS // P), "n": -(-T.N_NEURONS // P),
                 "a": -(-3 * T.N_L4 // P)}
        self.banks = {f"{k}_{b}": depth["a" if k == "ase" else "t" if k[0] == "t" else "n"]
                      for k in self.BANKS for b in range(P)}
        self.copies = self.copies_of(P)
        self.banks.update({k: depth["t"] for k in self.copies})
        self.banks.update(r_prev=T.N_L4, v_prev=T.N_L4, t_slot=T.N_TERMINALS,
                          connection_slot_of=T.N_L4)
        self.mem = {k: [self.locate(core, k)[i]._handle for i in range(d)]
                    for k, d in self.banks.items()}
        self.width = {k: len(self.locate(core, k)[0]) for k in self.banks}
        # the memories `read` needs, one reader per word
        self.reader = {k: self._readers(k) for k in
                       list(self.MAPS) + [f"{k}_{b}" for k in self.BANKED for b in range(P)]}
        # the variants' state H, where the build has it (the counters only if their variant is
        # on; golden 0 otherwise)
        episode = getattr(core, self.owner("hold_winner"))
        self.hold = [k for k in self.HOLD if hold and hasattr(episode, k)]
        names = self.REGISTERS + tuple(self.hold)
        self.reg = {k: self.locate(core, k)._handle for k in names}
        self.phase = core.receptors.phase._handle

    def _readers(self, k) -> list:
        """One call per word of memory k, its value as an unsigned int."""
        if self.width[k] <= 32:
            return [h.get_signal_val_long for h in self.mem[k]]
        return [functools.partial(_wide, h) for h in self.mem[k]]

    def _mem(self, k):
        return [f() for f in self._readers(k)]

    def _reg(self, k, count=1, signed=False) -> np.ndarray:
        bits = self.reg[k].get_signal_val_binstr()
        if count == 1 and not signed:
            return np.array([int(bits, 2)], np.int64)
        return _fields(bits, count, signed)

    def _slots(self, name: str) -> list[int]:
        """A banked memory in slot order (slot s = address s // P in bank s % P)."""
        P = self.lanes
        banks = [self._mem(f"{name}_{b}") for b in range(P)]
        return [banks[s % P][s // P] for s in range(len(banks[0]) * P)]

    def stale_copies(self) -> list[str]:
        """The y copies whose contents differ from their bank (ty_b), and "ti" if a live slot's
        terminal info word is not its terminal's (`term_info` of t_slot)."""
        stale = [k for k, bank in self.copies.items() if self._mem(k) != self._mem(bank)]
        t_count = int(self._reg("t_count")[0])
        t_slot = self._mem("t_slot")[:t_count]
        if self._slots("ti")[:t_count] != [term_info(k) for k in t_slot]:
            stale.append("ti")
        return stale

    def _words(self, k: str, n: int) -> np.ndarray:
        """The first n words of memory k."""
        return np.array([f() for f in self.reader[k][:n]], np.int64)

    def _live(self, k: str, n: int) -> np.ndarray:
        """Slots 0..n-1 of banked memory k (slot s = address s // P in bank s % P)."""
        P = self.lanes
        per = -(-n // P)
        words = np.array([f() for b in range(P) for f in self.reader[f"{k}_{b}"][:per]],
                         np.int64)
        return words.reshape(P, per).T.reshape(-1)[:n]

    def read(self) -> dict[str, np.ndarray]:
        """The state; of the memories only the live slots (the golden state of a slot that is
        not live is its rest value, whatever the word holds, so the others are not read)."""
        out = {}
        # terminals: slots 0..t_count-1 hold the live ones (t_slot: terminal of each slot)
        t_count = int(self._reg("t_count")[0])
        t_slot = self._words("t_slot", t_count)
        for k, rest in (("tx", int(ONE)), ("ty", 0), ("tu", 0)):
            v = np.full(T.N_TERMINALS, rest, np.int64)
            v[t_slot] = self._live(k, t_count)
            out[k] = v
        # neurons: slots 0..n_count-1 (slot word: in0, in1 as terminal slots or -1, neuron)
        n_count = int(self._reg("n_count")[0])
        word = self._live("nw", n_count)
        w = TID.width
        n = word >> 2 * w
        n_in = np.full((T.N_NEURONS, 2), -1, np.int64)
        for i in range(2):
            slot = (word >> w * i) & ((1 << w) - 1)
            slot -= (slot >> (w - 1)) << w
            # a slot past the live ones names no terminal: a value no golden n_in holds
            n_in[n, i] = np.where(slot < 0, -1, np.where(
                slot < t_count, t_slot[np.minimum(slot, t_count - 1)], T.N_TERMINALS + slot))
        for k in ("nv", "nref", "act"):
            v = np.zeros(T.N_NEURONS, np.int64)
            v[n] = self._live(k, n_count)
            out[k] = v
        out["n_in"] = n_in.reshape(-1)
        # ASE by item 3 l + m of the connection slot l of j (0 while j is not connected)
        l5_conn = self._reg("l5_conn", T.N_L4)
        j = np.flatnonzero(l5_conn)
        ase = np.zeros((T.N_L4, 3), np.int64)
        if j.size:
            item = 3 * self._words("connection_slot_of", T.N_L4)[j, None] + np.arange(3)
            ase[j] = self._live("ase", int(item.max()) + 1)[item]
        out["ase"] = ase.reshape(-1)
        for k, sg in self.PACKED.items():   # word N-1 first: word 0 in the low bits
            out[k] = _fields("".join([h.get_signal_val_binstr() for h in self.mem[k][::-1]]),
                             3 * T.N_L4, sg)
        for k, count in (("spk_out", T.N_NEURONS), ("n_live", T.N_NEURONS),
                         ("t_live", T.N_TERMINALS), ("complete", T.N_L4), ("cut", 3 * T.N_L4),
                         ("epoch", 3 * T.N_L4), ("cnt2", 2), ("cnt3", 2)):
            out[k] = self._reg(k, count)
        out["l5_conn"] = l5_conn
        for k, count in (("active", T.N_CLUSTERS), ("map2", 2 * T.N_L2), ("map3", 2 * T.N_L3)):
            out[k] = self._reg(k, count, True)
        out["ep"] = np.concatenate([self._reg("ep_run"), self._reg("ep_j"), self._reg("ep_m"),
                                    self._reg("ep_t"), self._reg("ep_chg"),
                                    self._reg("ep_l1", 4, True)])
        out["motor"] = np.concatenate([self._reg("motor_latch"), self._reg("motor_win"),
                                       self._reg("motor_fired")])
        out["clock"] = self._reg("clock")
        if self.hold:
            h = self.hold
            zeros = np.zeros(2, np.int64)
            out["hold"] = np.concatenate([
                self._reg("hold_winner", 2, True),
                self._reg("hold_ticks", 2) if "hold_ticks" in h else zeros,
                self._reg("hold_regime") - 1,
                self._reg("hold_out") if "hold_out" in h else zeros[:1],
                self._reg("hold_value") if "hold_value" in h else zeros[:1]])
        out["rec_phase"] = _fields(self.phase.get_signal_val_binstr(), 5, False)
        return out


async def readback_all(tb: Tb, rb_width: int, names) -> dict[str, np.ndarray]:
    """The regions ``names`` through the readback port, one address per cycle (pipelined)."""
    from cocotb.triggers import RisingEdge
    dut = tb.dut
    regions = [r for r in REGIONS if r.name in names]
    addrs = [(r, (r.number << INDEX_BITS) | (row * r.stride + col))
             for r in regions for row in range(r.depth // r.stride) for col in range(r.columns)]
    vals = []
    for i in range(len(addrs) + RB_LATENCY):
        if i < len(addrs):
            dut.rb_addr.value = addrs[i][1]
        await RisingEdge(dut.clk)
        if i >= RB_LATENCY:
            vals.append(tb.get("rb_data"))
    out: dict[str, list[int]] = {r.name: [] for r in regions}
    for (r, _), v in zip(addrs, vals):
        if r.signed and v >> (rb_width - 1):
            v -= 1 << rb_width
        out[r.name].append(v)
    return {k: np.array(v, np.int64) for k, v in out.items()}


def same(rtl: dict, gold: dict, names) -> bool:
    """Every field of ``names`` equal (`model.state.diff` finds no difference)."""
    return not diff(rtl, gold, names, first=0)


def compare(rtl: dict, gold: dict, names, tick: int, log, errors: list) -> int:
    """The fields of ``names`` that differ (`model.state.diff`; counted, the first few logged
    and kept)."""
    found = diff(rtl, gold, names)
    for d in found:
        if len(errors) < 12:
            errors.append(f"tick {tick}: {d} (rtl against golden)")
            log.error(errors[-1])
    return len(found)
