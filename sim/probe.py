"""What the controller is doing at a physics step, read after its ``run`` call: the follow side's
active layer-4 neuron and whether a learning movement (a TD episode, Sec. III-F) drives the motor.

`learning_probe` returns a reader for the backends that can tell: the float and golden models
from their ``state`` (``active``, ``ep[0]``); the RTL through its readback port (the same two
state words, which `hdl.verilated.rtl.RtlController` reads after every harness call), also
when it runs in lock step with the golden model (the ``rtl`` of
``sim.verification.cosim.Lockstep``). Other backends (the board, the rule-based references) get
None, and their trajectory leaves the two columns empty.
"""

from __future__ import annotations

from typing import Callable

from model import topology as T
from model.controller import Controller as ModelController
from model.frame import Side

__all__ = ["learning_probe"]


def learning_probe(controller, follow: Side) -> Callable[[], tuple[int, int]] | None:
    """A function of no arguments giving ``(l4_active, learning)`` after the last ``run``:
    the index of the follow side's active layer-4 neuron within its cluster (-1: none) and 1
    while a learning movement runs, else 0. None if ``controller`` cannot tell."""
    cluster, base = T.C_L4[int(follow)], T.L4_BASE[int(follow)]
    if isinstance(controller, ModelController):
        def from_state() -> tuple[int, int]:
            S = controller.state
            active = int(S.active[cluster])
            return (active - base if active >= 0 else -1), int(S.ep[0] != 0)
        return from_state
    rtl = getattr(controller, "rtl", controller)
    if getattr(rtl, "backend", None) == "rtl" and hasattr(rtl, "l4_watch"):
        side = int(follow)

        def from_readback() -> tuple[int, int]:
            active, running = rtl.l4_watch(side)
            return (active - base if active >= 0 else -1), int(running != 0)
        return from_readback
    return None
