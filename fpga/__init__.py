"""Board top levels and bitstreams: `boards` (the supported boards), `top` (the controller and its
UART link on a board's pins), `build` (``python -m fpga.build --board ulx3s``: bitstream and
report.json in fpga/build/<board>/), `fit` (``make fit``: Yosys fit checks on the target parts).
See docs/protocol.md for the link."""
