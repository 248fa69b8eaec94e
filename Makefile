# Quickstart: `make run` and `make test` work on a fresh machine with python3 and make.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test bench fuzz stress install clean

# The install compiles numba's kernels and the demo's CasADi code once (stack-warm), so the first run does not.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/python -m stack.warm
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/stack-run scenarios/parallel.yaml

test: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python bench/planner.py
	$(BIN)/python bench/footprint_kernels.py
	$(BIN)/python bench/nmpc.py
	$(BIN)/python bench/nmpc_moving.py
	$(BIN)/python bench/sweep.py --runs 30
	$(BIN)/python bench/drivable_grid.py
	$(BIN)/python bench/walled_bays.py
	$(BIN)/python bench/stack_run.py

# 1,000 mutated scenarios through the reader and through stack-run itself (long: outside `make test`).
fuzz: $(STAMP)
	FUZZ_EXAMPLES=1000 FUZZ_RUN=1 $(BIN)/python -m pytest -q tests/test_fuzz_scenarios.py

# The safety layer's stress campaign: unshipped layouts of every class at 1x, 2x and 3x the default disturbances,
# then the shipped scenarios' start grids (long: outside `make test` and `make bench`).
stress: $(STAMP)
	$(BIN)/python bench/stress.py --layouts unshipped --seeds 3 --out bench/results/stress/unshipped
	$(BIN)/python bench/stress.py --layouts shipped --starts 3 --seeds 2 --out bench/results/stress/shipped

clean:
	rm -rf $(VENV) build *.egg-info
