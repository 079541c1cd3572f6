# Two jobs, each setting up the project virtual environment (.venv) on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench validate clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)  ## the main job: resolve the paper's Figure 7 encounter analytically
	$(VENV)/bin/deconflict example fig7

test: $(STAMP)  ## the whole test suite
	$(PY) -m pytest

bench: $(STAMP)  ## the benchmarks; figures go to benchmarks/results/
	$(PY) -m benchmarks.analytic

validate: $(STAMP)  ## the paper's validation table
	$(PY) -m validation.paper

clean:
	rm -rf $(VENV) build *.egg-info
