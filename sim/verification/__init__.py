"""Implementations held against each other: ``cosim`` the RTL and the golden model in lock step
in the closed loop, ``comparison_page`` golden against RTL and float reference and the paper's
figures on one page (``trace_plots`` its traces), ``fuzz_link`` the board link under
corruption."""
