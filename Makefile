# Every target bootstraps .venv on first use, so a fresh machine needs only Python 3.11+, g++, make, perl.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

ARENA ?= exp1
BACKEND ?= golden
DURATION ?= 1500
SEED ?= 0

.PHONY: test cocotb curves bench-model sim bench-sim experiments clean bench-hdl fit

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip==24.3.1
	$(VENV)/bin/pip install --quiet -e .
	touch $@

test: $(STAMP)
	$(PY) -m pytest

# RTL against the golden model under cocotb + Verilator (builds in build/cocotb/<block>/).
# WAVES=1 records waveforms there, SEED=n changes the stimulus, OPT_FAST=-O.. the C++ flags.
cocotb: $(STAMP)
	$(PY) -m pytest cocotb_tests

# cycles/tick, ceil(updates / P), efficiency and Verilator ticks/s at P = 1, 2, 4, 8 (fully grown)
bench-hdl: $(STAMP)
	$(PY) -m hdl.bench

# Yosys fit checks: iCE40UP5K at P=1, ECP5-85F at P=8 (FIT="ecp5:4 ice40:2" for others)
fit: $(STAMP)
	$(PY) -m hdl.fit $(FIT)

curves: $(STAMP)
	$(PY) -m model.curves --out out/curves

bench-model: $(STAMP)
	$(PY) -m model.bench

sim: $(STAMP)
	$(PY) -m sim --arena $(ARENA) --backend $(BACKEND) --duration $(DURATION) --seed $(SEED) --out out/sim

experiments: $(STAMP)
	$(PY) -m sim.experiments --duration $(DURATION) --seed $(SEED)

bench-sim: $(STAMP)
	$(PY) -m sim.bench --arena $(ARENA) --backend $(BACKEND) --duration $(DURATION) --seed $(SEED)

clean:
	rm -rf build out fpga/build sim_build
