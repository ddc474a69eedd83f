# Two commands do everything on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup demo test test-fast lint bench clean

setup: $(STAMP)

# Every install goes through constraints.txt, so the resolver never picks another torch
# (torch==2.13.0 is the local CPU build; anything else downloads gigabytes of CUDA).
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	$(VENV)/bin/rerun analytics disable >/dev/null 2>&1 || true
	touch $(STAMP)

demo: setup
	$(PY) -m framework run +experiment=sphere

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: lint
	$(PY) -m pytest -q

# the inner loop: everything but the end-to-end runs (pytest -m slow)
test-fast: lint
	$(PY) -m pytest -q -m "not slow"

# speed and scale, each printing its ratios measured within one run (tens of minutes)
bench: setup
	$(PY) benchmarks/loop_timing.py
	$(PY) benchmarks/recording_overhead.py
	$(PY) benchmarks/tracking.py
	$(PY) benchmarks/view_graph_scaling.py
	$(PY) benchmarks/sweep_parallel.py

clean:
	rm -rf $(VENV) runs/cache
