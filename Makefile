# Two set-up commands (see README): `make demo` and `make test`.
# Each creates .venv and installs the package with all its extras on first use, then
# compiles the numba kernels once into their cache (python -m preshape.warmup).
# `make test-newest` does the same tests on the newest supported Python (.venv313), and
# `make wheel-check` builds the wheel and uses it outside the checkout (tools/wheel_check.py);
# .ci/run runs all of them.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= demo-output

# The newest supported Python (pyproject.toml's classifiers). With pyenv, its newest
# installed 3.13.x is selected for the command (pyenv's python3.13 shim needs it).
PYTHON_NEWEST ?= python3.13
PYENV_NEWEST = $(shell pyenv versions --bare 2>/dev/null | grep -E '^3\.13(\.[0-9]+)?$$' | tail -n 1)
VENV_NEWEST := .venv313
STAMP_NEWEST := $(VENV_NEWEST)/.installed

.PHONY: demo demo-quick test typecheck bench install install-newest test-newest wheel-check clean

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all,test]'
	$(BIN)/python -m preshape.warmup
	touch $(STAMP)

install: $(STAMP)

# No warm-up here: the tests compile what they use (the cache is per Python version).
$(STAMP_NEWEST): pyproject.toml setup.py
	$(if $(PYENV_NEWEST),PYENV_VERSION=$(PYENV_NEWEST)) $(PYTHON_NEWEST) -m venv $(VENV_NEWEST)
	$(VENV_NEWEST)/bin/python -m pip install --quiet --upgrade pip
	$(VENV_NEWEST)/bin/python -m pip install --quiet -e '.[all,test]'
	touch $(STAMP_NEWEST)

install-newest: $(STAMP_NEWEST)

# The kernels compiled ahead of time at install (preshape._ahead) are rebuilt when their
# source changed since (otherwise an edited kernel runs through numba until the next install).
# $(call ahead_fresh,VENV)
ahead_fresh = @$(1)/bin/python -c "import sys, preshape.timeopt, preshape._ahead as a; \
	sys.exit(a.status()[0] != 'loaded')" || $(1)/bin/python -m pip install --quiet --no-deps -e .

demo: $(STAMP)
	$(call ahead_fresh,$(VENV))
	$(BIN)/preshape demo --out $(DEMO_OUT)

demo-quick: $(STAMP)
	$(call ahead_fresh,$(VENV))
	$(BIN)/preshape demo --quick --out $(DEMO_OUT)

test: $(STAMP)
	$(call ahead_fresh,$(VENV))
	$(BIN)/python -m pytest -q

test-newest: $(STAMP_NEWEST)
	$(call ahead_fresh,$(VENV_NEWEST))
	$(VENV_NEWEST)/bin/python --version
	$(VENV_NEWEST)/bin/python -m pytest -q

# mypy on src/ (configuration and strictness: [tool.mypy] in pyproject.toml)
typecheck: $(STAMP)
	$(BIN)/python -m mypy src

# the wheel, built and installed in a fresh venv outside the checkout, used by name
wheel-check: $(STAMP)
	$(BIN)/python tools/wheel_check.py

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_timeopt.py
	$(BIN)/python benchmarks/bench_plant.py
	$(BIN)/python benchmarks/bench_learning.py
	$(BIN)/python benchmarks/bench_startup.py
	$(BIN)/python benchmarks/bench_dynamics.py
	$(BIN)/python benchmarks/bench_tool_path.py
	$(BIN)/python benchmarks/bench_six_joint.py
	$(BIN)/python benchmarks/bench_smooth.py

clean:
	rm -rf $(VENV) $(VENV_NEWEST) $(DEMO_OUT) build src/*.egg-info
