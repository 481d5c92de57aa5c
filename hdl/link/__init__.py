"""The board's UART link: receiver and transmitter, the request parser, the telemetry responder,
and `BoardLink`, the controller behind them (docs/protocol.md). `protocol` is the pure-Python
layout and host-side codec the RTL is generated from."""

from .board import BoardLink
from .parser import FrameParser
from .responder import Responder
from .uart import UARTRx, UARTTx

__all__ = ["BoardLink", "FrameParser", "Responder", "UARTRx", "UARTTx"]
