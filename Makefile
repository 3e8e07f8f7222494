# Two entry points for a fresh clone: `make run` and `make test`.
# Each creates/updates the project's own virtual environment (.venv) from the
# pinned set in requirements/constraints.txt, then does its job.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
CONSTRAINTS := requirements/constraints.txt
CORE_STAMP := $(VENV)/.installed-core
ALL_STAMP := $(VENV)/.installed-all

.PHONY: run test lint format lock clean

$(PY):
	$(PYTHON) -m venv $(VENV)

# Runtime dependencies only: what `pps-explore` needs.
$(CORE_STAMP): pyproject.toml $(CONSTRAINTS) | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check -c $(CONSTRAINTS) -e .
	touch $@

# Everything: runtime, benchmark suite (torch CPU, SB3, d3rlpy, ray for the grid),
# MuJoCo for the MuJoCo adapter, TorchRL for its loader, and dev tools.
$(ALL_STAMP): pyproject.toml $(CONSTRAINTS) | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check -c $(CONSTRAINTS) -e '.[bench,dev,ray,mujoco,torchrl]'
	touch $@ $(CORE_STAMP)

# The main job. Same seed, same dataset: a rerun replaces it (RUN_ARGS= to refuse instead).
RUN_ARGS ?= --overwrite
run: $(CORE_STAMP)
	$(VENV)/bin/pps-explore --env Acrobot-cont --steps 1e5 $(RUN_ARGS)

# pytest in TEST_WORKERS processes (pytest-xdist), one test file per process at a time
# (module fixtures are built once); TEST_WORKERS=0 runs it in this process alone.
TEST_WORKERS ?= 2
test: $(ALL_STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: $(ALL_STAMP)
	$(VENV)/bin/ruff check .

format: $(ALL_STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# Refresh the pinned set from a fresh environment resolved from pyproject's ranges.
lock:
	rm -rf /tmp/pps-lock-venv && $(PYTHON) -m venv /tmp/pps-lock-venv
	/tmp/pps-lock-venv/bin/pip install --quiet 'torch==2.13.0' 'gymnasium==1.0.0' -e '.[bench,dev,ray,mujoco,torchrl]'
	{ sed -n '1,/^# Regenerate/p' $(CONSTRAINTS); /tmp/pps-lock-venv/bin/pip freeze --exclude-editable \
	  | sed 's/^torch==\(.*\)+cpu/torch==\1/'; } > $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
