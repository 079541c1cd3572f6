# Two jobs, each setting up the project virtual environment (.venv) on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test test-fast bench docs validate validate-quick clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)  ## the main job: solve the paper's three-UAV example with the optimiser, figures to figures/
	$(VENV)/bin/deconflict solve examples/three_uav.toml --plot figures

test: $(STAMP)  ## the whole test suite, on every core (its dynamic solves take most of it)
	PYTHONHASHSEED=0 $(PY) -m pytest -n auto --dist worksteal --durations=20  # (one hash seed: every worker collects the same parametrised ids)

test-fast: $(STAMP)  ## the loop while changing code (about 80 s): the suite without its tests marked slow
	PYTHONHASHSEED=0 $(PY) -m pytest -n auto --dist worksteal -m "not slow"

docs: $(STAMP)  ## the generated pages of docs/: CLI reference, encounter format, the results' tables
	$(PY) docs/generate.py

bench: $(STAMP)  ## the benchmarks; figures go to benchmarks/results/
	$(PY) -m benchmarks.analytic
	$(PY) -m benchmarks.optimiser
	$(PY) -m benchmarks.dynamic
	$(PY) -m benchmarks.study
	$(PY) -m benchmarks.nlp_cache

validate: $(STAMP)  ## the validation campaigns: the paper's table, the circle problem, the dynamic model, the closed loop
	$(PY) -m validation.paper
	$(PY) -m validation.circle
	$(PY) -m validation.column --plot validation/figures
	$(PY) -m validation.dynamic --count 1000 --workers 2 --out validation/results/dynamic.csv
	$(PY) -m validation.closed_loop --count 500 --workers 2 --out validation/results/closed_loop.csv

validate-quick: $(STAMP)  ## the same campaigns, small (a minute or two): what `deconflict validate` ran
	$(PY) -m validation.paper
	$(PY) -m validation.circle --n 3 5
	$(PY) -m validation.column --models instantaneous
	$(PY) -m validation.dynamic --count 6

clean:
	rm -rf $(VENV) build *.egg-info
