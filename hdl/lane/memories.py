"""The lane controller's memories: the per-lane banks of the terminal, neuron and ASE state, the
replicated y, r_prev / v_prev, the slot maps; the INIT sweep after reset; and who may address
them.

Every block that reads or writes a memory does so through requests of its own (`ReadRequest`,
`WriteRequest`, `MapRead`), collected in one interface per block, its *client* signature
(`Geometry.client`); `Memories` has one flipped member per client and drives each memory port
from its clients' requests in a fixed order, a later client winning (`READERS`, `WRITERS`): in
the cycles where the schedule lets two blocks address one port (the readback while idle, the
passes while they issue, the control steps in between) at most one of them asks. The INIT sweep
writes last.

Slot s of a banked memory is address s // P of bank s % P. The slot maps are read
asynchronously (distributed RAM): each reader has a port of its own (`MAP_READERS`), so they need
no arbitration; only growth writes them, and every entry is written before it is read, so the
INIT sweep leaves them alone.
"""

from __future__ import annotations

from dataclasses import dataclass

from amaranth.hdl import Array, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out
from amaranth.utils import ceil_log2

from model import topology as T
from model.fixed import ASE_BITS, MEM_BITS, ONE, FixedParams

from ..consts import bits_for, class_column, rom
from ..schedule import init_cycles
from ..synapse import U_BITS, X_BITS, Y_BITS
from .common import J_BITS, N_MOVES, N_SLOTS, NEURON_BITS, TERM_BITS, TID

__all__ = ["ReadRequest", "WriteRequest", "MapRead", "Geometry", "Memories", "join", "y_read",
           "BANKED", "READERS", "WRITERS", "MAP_READERS", "MAPS", "CLIENTS"]


class ReadRequest(wiring.Signature):
    """A client's read of a synchronous port: ``addr`` in a cycle where ``en`` is high, ``data``
    the next cycle (shared by every client of the port)."""

    def __init__(self, addr_width: int, shape):
        super().__init__({"en": Out(1), "addr": Out(addr_width), "data": In(shape)})


class WriteRequest(wiring.Signature):
    """A client's write: ``data`` at ``addr`` in a cycle where ``en`` is not 0 (one bit per
    granule)."""

    def __init__(self, addr_width: int, shape, granules: int = 1):
        super().__init__({"en": Out(granules), "addr": Out(addr_width), "data": Out(shape)})


class MapRead(wiring.Signature):
    """An asynchronous read port of a slot map, the client's own: ``data`` in the same cycle."""

    def __init__(self, addr_width: int, shape):
        super().__init__({"addr": Out(addr_width), "data": In(shape)})


# banked memories (``<kind>_<bank>``): their readers and writers, a later one winning
BANKED = ("ti", "tx", "ty", "tu", "nv", "nref", "act", "nw", "ase")
READERS = {
    "ti": ("terminal",),
    "tx": ("terminal", "readback"), "ty": ("terminal", "readback"),
    "tu": ("terminal", "readback"),
    "nv": ("neuron", "readback"), "nref": ("neuron", "readback"), "act": ("neuron", "readback"),
    "nw": ("neuron", "readback"),
    "ase": ("l5", "td", "readback"),
    "r_prev": ("readback", "td"), "v_prev": ("readback", "td"),
}
WRITERS = {
    "ti": ("growth",),
    "tx": ("terminal",), "ty": ("terminal",), "tu": ("terminal",),
    "nv": ("neuron",), "nref": ("neuron",), "act": ("neuron",),
    "nw": ("growth",),
    "ase": ("td", "episode"),
    "r_prev": ("td",), "v_prev": ("td",),
}
# y of the terminal slots, replicated: copy (r, b) of bank b serves reader r (lane r // 2: its
# first neuron input or its layer-5 terminal, r even; its second input, r odd), so the 2 P reads
# of a cycle may hit any banks; every copy of bank b is written by lane b of the terminal pass.
# Readers 2 i are the layer-5 pass's and the neuron pass's (in that order), readers 2 i + 1 the
# neuron pass's.
Y_READERS = ("l5", "neuron")
Y_WRITER = "terminal"
# the slot maps: terminal of a slot, slot of a terminal, slot of a neuron; of each layer-5
# connection slot the layer-4 neuron and the terminal slot; the connection slot of each layer-4
# neuron. Readers: how many ports each client has (None: one per lane; "relearn": 2 with
# C.relearn_ticks, else 1)
MAPS = ("t_slot", "t_slot_of", "n_slot_of", "c_slot", "c_terminal_slot", "connection_slot_of")
MAP_READERS = {
    "t_slot": {"readback": 1},
    "t_slot_of": {"growth": 2, "readback": 1},
    "n_slot_of": {"readback": 1},
    "c_slot": {"l5": None},
    "c_terminal_slot": {"l5": None},
    "connection_slot_of": {"episode": "relearn", "readback": 1},   # relearning's, the start's
}
MAP_WRITER = "growth"
CLIENTS = ("l5", "neuron", "terminal", "growth", "td", "episode", "readback")


@dataclass(frozen=True)
class Geometry:
    """Depths and word widths of every memory at P = lanes, and the client signatures."""
    lanes: int
    widths: dict
    depths: dict
    relearn: bool

    @classmethod
    def of(cls, fixed: FixedParams, lanes: int, r_bits: int, v_bits: int) -> "Geometry":
        P = lanes
        t_depth, n_depth = -(-T.N_TERMINALS // P), -(-N_SLOTS // P)
        a_depth = -(-N_MOVES * T.N_L4 // P)
        cls_bits = bits_for(len(class_column(fixed, "theta")) - 1)
        widths = {"ti": 1 + NEURON_BITS + cls_bits, "tx": X_BITS, "ty": Y_BITS, "tu": U_BITS,
                  "nv": MEM_BITS, "nref": bits_for(fixed.refractory),
                  "act": bits_for(fixed.act_max), "nw": 2 * TID.width + NEURON_BITS,
                  "ase": ASE_BITS, "y": Y_BITS, "r_prev": N_MOVES * r_bits,
                  "v_prev": N_MOVES * v_bits,
                  "t_slot": TERM_BITS, "t_slot_of": TERM_BITS, "n_slot_of": NEURON_BITS,
                  "c_slot": J_BITS, "c_terminal_slot": TERM_BITS, "connection_slot_of": J_BITS}
        depths = {"ti": t_depth, "tx": t_depth, "ty": t_depth, "tu": t_depth, "y": t_depth,
                  "nv": n_depth, "nref": n_depth, "act": n_depth, "nw": n_depth,
                  "ase": a_depth, "r_prev": T.N_L4, "v_prev": T.N_L4,
                  "t_slot": T.N_TERMINALS, "t_slot_of": T.N_TERMINALS, "n_slot_of": N_SLOTS,
                  "c_slot": T.N_L4, "c_terminal_slot": T.N_L4, "connection_slot_of": T.N_L4}
        return cls(lanes=P, widths=widths, depths=depths, relearn=bool(fixed.relearn_ticks))

    @property
    def lane_bits(self) -> int:
        """log2 P: slot s lies in bank s mod P at address s >> lane_bits."""
        return self.lanes.bit_length() - 1

    def addr_bits(self, kind: str) -> int:
        return ceil_log2(self.depths[kind])

    def granules(self, kind: str) -> int:
        return N_MOVES if kind in ("r_prev", "v_prev") else 1

    def _read(self, kind):
        return ReadRequest(self.addr_bits(kind), self.widths[kind])

    def _write(self, kind):
        return WriteRequest(self.addr_bits(kind), self.widths[kind], self.granules(kind))

    def y_readers(self, client: str) -> list[int]:
        """The readers r of the replicated y a client addresses (its ``y_rd[k]`` is reader
        ``y_readers(client)[k]``)."""
        P = self.lanes
        if client == "l5":
            return [2 * i for i in range(P)]
        if client == "neuron":
            return list(range(2 * P))
        return []

    def map_ports(self, name: str, client: str) -> int:
        n = MAP_READERS[name].get(client, 0)
        return self.lanes if n is None else 1 + self.relearn if n == "relearn" else n

    def client(self, client: str) -> wiring.Signature:
        """The memory requests of one client (`CLIENTS`), from its side: ``<kind>_rd`` /
        ``<kind>_wr`` (arrays over the banks for the banked memories), ``y_rd`` (by reader of
        `y_readers`, then bank), ``y_wr`` (by bank: every copy), ``<map>_rd`` (its ports),
        ``<map>_wr``."""
        P = self.lanes
        members = {}
        for kind in BANKED + ("r_prev", "v_prev"):
            banks = (P,) if kind in BANKED else ()
            if client in READERS[kind]:
                members[f"{kind}_rd"] = Out(self._read(kind)).array(*banks)
            if client in WRITERS[kind]:
                members[f"{kind}_wr"] = Out(self._write(kind)).array(*banks)
        readers = self.y_readers(client)
        if readers:
            members["y_rd"] = Out(self._read("y")).array(len(readers), P)
        if client == Y_WRITER:
            members["y_wr"] = Out(self._write("y")).array(P)
        for name in MAPS:
            n = self.map_ports(name, client)
            if n:
                members[f"{name}_rd"] = Out(MapRead(self.addr_bits(name),
                                                    self.widths[name])).array(n)
            if client == MAP_WRITER:
                members[f"{name}_wr"] = Out(self._write(name))
        return wiring.Signature(members)


def join(m: Module, client, memories_side) -> None:
    """Connect a client's requests (its ``mem`` member) to its member of `Memories`
    (`wiring.connect`, which does not index the arrays of a flipped interface)."""
    served = wiring.flipped(memories_side)
    for path, member, value in client.signature.flatten(client):
        other = served
        for step in path:
            other = other[step] if isinstance(step, int) else getattr(other, step)
        m.d.comb += other.eq(value) if member.flow == Out else value.eq(other)


class Memories(wiring.Component):
    """Every memory of the lane controller, its ports driven by the clients' requests, and the
    INIT sweep.

    Parameters
    ----------
    geometry : Geometry
        Depths and widths (`Geometry.of`).
    ase_init : int
        Every ASE word's initial value (connect_layer5's value: a connection slot is taken once,
        so it is never written on connecting).
    t_infos : sequence of int
        The terminal info words of the always-live terminals, which take the first slots.
    slot_words : sequence of int
        The neuron slot words of every slot after reset (the always-live neurons' first).
    empty_word : int
        The slot word of a slot past the end (a bank's last address when P does not divide the
        slot count).
    t_fixed, n_fixed : sequence of int
        The always-live terminals and neurons in slot order (the slot maps' initial entries).

    Members
    -------
    init : In(1)
        The INIT sweep runs: in this cycle every word at ``init_addr`` of every memory (but the
        slot maps) is written with its initial value.
    init_addr : In(range(init_cycles(P) + 1))
    l5, neuron, terminal, growth, td, episode, readback : In(geometry.client(name))
        Each client's requests (`Geometry.client`).
    """

    def __init__(self, *, geometry: Geometry, ase_init: int, t_infos, slot_words, empty_word: int,
                 t_fixed, n_fixed):
        self._geo = geometry
        self._ase_init = int(ase_init)
        self._t_infos = [int(v) for v in t_infos]
        self._slot_words = [int(v) for v in slot_words]
        self._empty_word = int(empty_word)
        self._t_fixed = [int(k) for k in t_fixed]
        self._n_fixed = [int(n) for n in n_fixed]
        members = {"init": In(1), "init_addr": In(range(init_cycles(geometry.lanes) + 1))}
        members.update({c: In(geometry.client(c)) for c in CLIENTS})
        super().__init__(members)

    @property
    def geometry(self) -> Geometry:
        return self._geo

    def elaborate(self, platform):
        m = Module()
        geo, P = self._geo, self._geo.lanes
        w, d = geo.widths, geo.depths
        t_depth, n_depth, a_depth = d["tx"], d["nv"], d["ase"]
        mems = {}
        for i in range(P):
            infos = self._t_infos[i::P]
            mems[f"ti_{i}"] = Memory(shape=w["ti"], depth=t_depth,
                                     init=infos + [0] * (t_depth - len(infos)))
            mems[f"tx_{i}"] = Memory(shape=w["tx"], depth=t_depth, init=[ONE] * t_depth)
            mems[f"ty_{i}"] = Memory(shape=w["ty"], depth=t_depth, init=[])
            mems[f"tu_{i}"] = Memory(shape=w["tu"], depth=t_depth, init=[])
            mems[f"nv_{i}"] = Memory(shape=w["nv"], depth=n_depth, init=[])
            mems[f"nref_{i}"] = Memory(shape=w["nref"], depth=n_depth, init=[])
            mems[f"act_{i}"] = Memory(shape=w["act"], depth=n_depth, init=[])
            words = self._slot_words[i::P]
            mems[f"nw_{i}"] = Memory(shape=w["nw"], depth=n_depth,
                                     init=words + [self._empty_word] * (n_depth - len(words)))
        for r in range(2 * P):
            for b in range(P):
                mems[f"y{r}_{b}"] = Memory(shape=w["y"], depth=t_depth, init=[])
        # layer-4 -> layer-5 efficacy by item 3 l + m (connection slot l, movement m), bank =
        # item mod P
        for b in range(P):
            mems[f"ase_{b}"] = Memory(shape=w["ase"], depth=a_depth,
                                      init=[self._ase_init] * a_depth)
        mems["r_prev"] = Memory(shape=w["r_prev"], depth=T.N_L4, init=[])
        mems["v_prev"] = Memory(shape=w["v_prev"], depth=T.N_L4, init=[])
        for name, mm in mems.items():
            m.submodules[name] = mm
        t_fixed = self._t_fixed
        maps = {
            "t_slot": Memory(shape=w["t_slot"], depth=T.N_TERMINALS,
                             init=t_fixed + [0] * (T.N_TERMINALS - len(t_fixed))),
            "t_slot_of": Memory(shape=w["t_slot_of"], depth=T.N_TERMINALS,
                                init=[t_fixed.index(k) if k in t_fixed else 0
                                      for k in range(T.N_TERMINALS)]),
            "n_slot_of": Memory(shape=w["n_slot_of"], depth=N_SLOTS,
                                init=[self._n_fixed.index(n) if n in self._n_fixed else 0
                                      for n in range(N_SLOTS)]),
            "c_slot": Memory(shape=w["c_slot"], depth=T.N_L4, init=[]),
            "c_terminal_slot": Memory(shape=w["c_terminal_slot"], depth=T.N_L4, init=[]),
            "connection_slot_of": Memory(shape=w["connection_slot_of"], depth=T.N_L4, init=[]),
        }
        for name, mm in maps.items():
            m.submodules[name] = mm
        self.elaborated = {**mems, **maps}        # (what a testbench reads)
        rd = {name: mm.read_port() for name, mm in mems.items()}
        wr = {name: mm.write_port() for name, mm in mems.items()
              if name not in ("r_prev", "v_prev")}
        for name in ("r_prev", "v_prev"):
            wr[name] = mems[name].write_port(granularity=w[name] // N_MOVES)
        # the clients' side of each interface (a flipped interface does not index its arrays)
        clients = {c: wiring.flipped(getattr(self, c)) for c in CLIENTS}

        # the first client's request drives a port while no later one asks (its address and
        # data are 0 outside its requests, or always driven: the passes' write-backs)
        def serve_read(port, requests):
            m.d.comb += port.addr.eq(requests[0].addr)
            for req in requests[1:]:
                with m.If(req.en):
                    m.d.comb += port.addr.eq(req.addr)
            m.d.comb += [req.data.eq(port.data) for req in requests]

        def serve_write(port, requests):
            first = requests[0]
            m.d.comb += [port.addr.eq(first.addr), port.data.eq(first.data), port.en.eq(first.en)]
            for req in requests[1:]:
                with m.If(req.en.any()):
                    m.d.comb += [port.addr.eq(req.addr), port.data.eq(req.data),
                                 port.en.eq(req.en)]

        for kind in BANKED:
            for b in range(P):
                serve_read(rd[f"{kind}_{b}"], [getattr(clients[c], f"{kind}_rd")[b]
                                               for c in READERS[kind]])
                serve_write(wr[f"{kind}_{b}"], [getattr(clients[c], f"{kind}_wr")[b]
                                                for c in WRITERS[kind]])
        for kind in ("r_prev", "v_prev"):
            serve_read(rd[kind], [getattr(clients[c], f"{kind}_rd") for c in READERS[kind]])
            serve_write(wr[kind], [getattr(clients[c], f"{kind}_wr") for c in WRITERS[kind]])
        for r in range(2 * P):
            users = [c for c in Y_READERS if r in geo.y_readers(c)]
            for b in range(P):
                serve_read(rd[f"y{r}_{b}"], [clients[c].y_rd[geo.y_readers(c).index(r)][b]
                                             for c in users])
        for b in range(P):
            for r in range(2 * P):
                serve_write(wr[f"y{r}_{b}"], [clients[Y_WRITER].y_wr[b]])
        for name, mm in maps.items():
            for c in CLIENTS:
                for req in (getattr(clients[c], f"{name}_rd") if geo.map_ports(name, c) else []):
                    port = mm.read_port(domain="comb")
                    m.d.comb += [port.addr.eq(req.addr), req.data.eq(port.data)]
            port = mm.write_port()
            req = getattr(clients[MAP_WRITER], f"{name}_wr")
            m.d.comb += [port.addr.eq(req.addr), port.data.eq(req.data), port.en.eq(req.en)]

        # the INIT sweep: every word of every memory but the slot maps, one address per cycle
        with m.If(self.init):
            for name, mm in mems.items():
                init = [int(v) for v in mm.init] + [0] * (mm.depth - len(mm.init))
                value = (init[0] if len(set(init)) == 1 else
                         rom(m, self.init_addr, init, name=f"init_{name}",
                             width=len(wr[name].data)))
                with m.If(self.init_addr < mm.depth):
                    m.d.comb += [wr[name].addr.eq(self.init_addr), wr[name].data.eq(value),
                                 wr[name].en.eq((1 << len(wr[name].en)) - 1)]
        return m


def y_read(m: Module, requests, slot, en, lanes: int, name: str):
    """One reader of the replicated y (``requests``: its read of each bank): in a cycle where
    en, address every bank's copy with slot // P; returns the data of the slot's bank (the next
    cycle)."""
    lg = lanes.bit_length() - 1
    bank_q = Signal(max(lg, 1), name=name)
    with m.If(en):
        m.d.comb += [requests[b].en.eq(1) for b in range(lanes)]
        m.d.comb += [requests[b].addr.eq(slot >> lg) for b in range(lanes)]
        if lg:
            m.d.sync += bank_q.eq(slot[:lg])
    return Array(requests[b].data for b in range(lanes))[bank_q]
