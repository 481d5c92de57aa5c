"""Loop controllers that are neither a model (`model.controller`) nor the Verilated RTL
(`hdl.verilated.rtl`): ``board`` the controller on an FPGA board over its UART, ``oracle`` the
rule-based references. `sim.loop.controller_for` makes them by backend name."""
