# Set-up is part of every target: on a fresh machine `make demo` or `make test` creates .venv,
# installs the package with its test extra, then runs.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test bench venv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/dhm-posture solve environments/a_reach_over_box.yaml -o demo_output/a_reach_over_box
	$(VENV)/bin/dhm-posture report demo_output/a_reach_over_box -o demo_output/a_reach_over_box/report.html

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[test,bench]"
	$(PY) benchmarks/bench_model.py
	$(PY) benchmarks/bench_solver.py
	$(PY) benchmarks/bench_features.py
	$(PY) benchmarks/bench_scenario.py

clean:
	rm -rf $(VENV) demo_output .pytest_cache
