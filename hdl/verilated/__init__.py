"""The Verilated controller as a simulator backend (`hdl.verilated.rtl.RtlController`)."""
