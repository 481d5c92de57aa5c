"""The board's UART link: receiver and transmitter, the request parser, the tick runner, the
telemetry responder, and `BoardLink`, the controller behind them (docs/protocol.md).
`protocol` is the pure-Python layout and host-side codec the RTL is generated from;
`reference` a Python reference of the board's side, `formal` the proof of its parser (the
differential fuzz, which also runs the host's reader, is `sim.verification.fuzz_link`)."""

from .board import BoardLink
from .parser import FrameParser
from .responder import Responder
from .runner import TickRunner
from .uart import UARTRx, UARTTx

__all__ = ["BoardLink", "FrameParser", "Responder", "TickRunner", "UARTRx", "UARTTx"]
