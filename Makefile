# Every target bootstraps .venv on first use, so a fresh machine needs only Python 3.11+, g++, make, perl.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

ARENA ?= exp1
# BACKEND unset: make sim runs rtl (the Verilated controller), make bench-sim golden then float,
# make evaluate golden
BACKEND ?=
DURATION ?= 1500
SEED ?= 0
# metres subtracted from the front laser region (unset: sim.world.laser.FRONT_OFFSET_M, 0.192, from
# the front of the body; 0: from the laser)
FRONT_OFFSET ?=
# LIMITER=0: the controller's command drives the wheels as it is (no safety limiter,
# sim/world/limiter.py)
LIMITER ?=
# PROTOCOL=paper: every departure from a value the paper states restored
# (sim/research/departures.py)
PROTOCOL ?=
# NOISE=3: three times the simulator's sensor noise (0: none)
NOISE ?=

.PHONY: test cocotb curves bench-model sim animate bench-sim experiments evaluate ablate noise search clean cosim compare bench-rtl bench-hdl fit bitstream

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip==24.3.1
	$(VENV)/bin/pip install --quiet -e .
	touch $@

# the tests on TEST_JOBS processes (pytest-xdist; a module whose tests share a module fixture
# runs in one of them: its xdist_group mark)
TEST_JOBS ?= 2
test: $(STAMP)
	$(PY) -m pytest -n $(TEST_JOBS) --dist loadgroup

# RTL against the golden model under cocotb + Verilator (builds in build/cocotb/<block>/).
# WAVES=1 records waveforms there, SEED=n changes the stimulus, OPT_FAST=-O.. the C++ flags.
cocotb: $(STAMP)
	$(PY) -m pytest -n $(TEST_JOBS) --dist loadgroup cocotb_tests

# cycles/tick, ceil(updates / P), efficiency and Verilator ticks/s at P = 1, 2, 4, 8 (fully grown)
bench-hdl: $(STAMP)
	$(PY) -m hdl.lane_efficiency

# Yosys fit checks: iCE40UP5K the sequencer, ECP5-85F at P=8 (FIT="ecp5:4 ice40:2" for others)
fit: $(STAMP)
	$(PY) -m fpga.fit $(FIT)

curves: $(STAMP)
	$(PY) -m model.curves --out out/curves

bench-model: $(STAMP)
	$(PY) -m model.tick_rate

sim: $(STAMP)
	$(PY) -m sim --arena $(ARENA) --backend $(or $(BACKEND),rtl) --duration $(DURATION) --seed $(SEED) \
		$(if $(FRONT_OFFSET),--front-offset $(FRONT_OFFSET)) $(if $(filter 0,$(LIMITER)),--no-limiter) \
		$(if $(PROTOCOL),--protocol $(PROTOCOL)) $(if $(NOISE),--noise $(NOISE)) --out out/sim

# the animation of a run (and its page) remade from the run's files: make animate RUN=out/sim/exp1-golden
RUN ?= out/sim/$(ARENA)-$(or $(BACKEND),rtl)
animate: $(STAMP)
	$(PY) -m sim.output.animate $(RUN)

experiments: $(STAMP)
	$(PY) -m sim.research.experiments --duration $(DURATION) --seed $(SEED)

# a parameter change judged on make experiments' sequence at several seeds, golden backend
# (sim/research/evaluate.py): make evaluate SET="learning.relearn_after_ms=0 activity.decay_shift=7"
SET ?=
# seeds 0-4 tune, 5-9 validate; JOBS processes (default one per core); RESTORE="epoch turn_reward":
# those departures restored (sim/research/departures.py); out/evaluate/<label>/report.json and
# in_band.png
SEEDS ?= 0,1,2,3,4,5,6,7,8,9
JOBS ?=
RESTORE ?=
evaluate: $(STAMP)
	$(PY) -m sim.research.evaluate $(foreach s,$(SET),--set $(s)) --seeds $(SEEDS) \
		--duration $(DURATION) \
		$(if $(FRONT_OFFSET),--front-offset $(FRONT_OFFSET)) $(if $(filter 0,$(LIMITER)),--no-limiter) \
		$(if $(PROTOCOL),--protocol $(PROTOCOL)) $(foreach r,$(RESTORE),--restore $(r)) \
		$(if $(NOISE),--noise $(NOISE)) $(if $(JOBS),--jobs $(JOBS)) $(if $(BACKEND),--backend $(BACKEND))

# each departure from the paper restored alone (sim/research/ablate.py): the validation seeds, no
# limiter; out/ablate/departures.md, the table of docs/model.md (finished seeds are reused)
ablate: $(STAMP)
	$(PY) -m sim.research.ablate --duration $(DURATION) $(if $(JOBS),--jobs $(JOBS))

# the defaults at 0x, 1x, 3x and 10x the sensor noise (sim/research/noise_sweep.py): the validation
# seeds, no limiter; out/noise/noise.md and noise.png
noise: $(STAMP)
	$(PY) -m sim.research.noise_sweep --duration $(DURATION) $(if $(JOBS),--jobs $(JOBS))

# Optuna over the CHOICE values and protocol variants (sim/research/search.py), the tuning seeds
# only; the study in out/search/ resumes; TRIALS more trials
TRIALS ?= 10
search: $(STAMP)
	$(PY) -m sim.research.search --trials $(TRIALS) --duration $(DURATION) $(if $(JOBS),--jobs $(JOBS))

bench-sim: $(STAMP)
	$(PY) -m sim.benchmarks.wall_time --arena $(ARENA) $(if $(BACKEND),--backend $(BACKEND)) --duration $(DURATION) --seed $(SEED)

# The Verilated RTL in the loop against the golden model, tick by tick (zero mismatches, exit 1
# otherwise); the RTL library is built into build/rtl/ on first use. STATE_EVERY: ticks between
# full-state comparisons through the readback port.
STATE_EVERY ?= 100
# lanes of the RTL in the lock-step comparison (1, 2, 4, 8)
LANES ?= 1
cosim: $(STAMP)
	$(PY) -m sim.verification.cosim --arena $(ARENA) --duration $(DURATION) --seed $(SEED) \
		--state-every $(STATE_EVERY) --lanes $(LANES) --no-progress

bench-rtl: $(STAMP)
	$(PY) -m sim.benchmarks.rtl_wall_time --arena $(ARENA) --duration $(DURATION) --seed $(SEED)

# out/compare/: golden vs RTL traces, golden vs float error, paper figures, index.html
compare: $(STAMP)
	$(PY) -m sim.verification.comparison_page --out out/compare --seed $(SEED)

clean:
	rm -rf build out fpga/build sim_build

# FPGA boards (fpga/, docs/protocol.md). `make bitstream BOARD=ulx3s|icebreaker [LANES=P]` writes
# fpga/build/<board>/ (bitstream, report.json; P defaults to the board's, fpga/boards.py); `make sim BACKEND=board PORT=/dev/ttyUSB1` drives
# the simulated robot with the controller on a board over its UART.
BOARD ?= ulx3s
PORT ?=
export SNN_BOARD_PORT = $(PORT)
.PHONY: bitstream
bitstream: $(STAMP)
	$(PY) -m fpga.build --board $(BOARD) $(if $(filter command line,$(origin LANES)),--lanes $(LANES))

# The link under corruption (sim/verification/fuzz_link.py): 100 000 corrupted requests through the
# reference parser and the Verilated FrameParser (identical verdicts, none accepted), 100 000
# corrupted responses through the host's reader (none accepted). FUZZ_SEED=n for other cases.
FUZZ_SEED ?= 0
.PHONY: fuzz-link
fuzz-link: $(STAMP)
	$(PY) -m sim.verification.fuzz_link --requests 100000 --responses 100000 --seed $(FUZZ_SEED)

# The proof that the request parser passes a frame on only if its CRC checks and never while a
# tick runs (hdl/link/formal.py: SymbiYosys with z3, k-induction); files in build/formal/
.PHONY: formal
formal: $(STAMP)
	$(PY) -m hdl.link.formal

# The closed loop's real-time factor over the link on the simulated board top (cocotb +
# Verilator): 10-tick burst requests of exp1 frames at 115 200 and 3 000 000 baud
.PHONY: bench-board
bench-board: $(STAMP)
	$(PY) -m cocotb_tests.test_board
