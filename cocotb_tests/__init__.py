"""cocotb + Verilator regressions of the RTL (`hdl/`) against the golden model (`model/golden/`).

Each test_*.py holds the cocotb tests of one block and a pytest function that builds and runs
them (`hdl.verilated.cocotb_runner.run_cocotb`); `make cocotb` runs them all."""
