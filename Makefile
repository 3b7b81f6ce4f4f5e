# Two commands do all the set-up on a fresh machine: `make train` and `make test`.
# Each creates the virtual env .venv on first use and installs the project into it.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# A CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build.
TORCH_SPEC ?= torch==2.13.0

.PHONY: install test test-fast train evaluate benchmark docs clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet $(TORCH_SPEC)
	$(PY) -m pip install --quiet -e ".[test]"
	touch $@

install: $(VENV)/.installed

test: install
	$(PY) -m pytest -n 2 --dist worksteal -q --durations=15

test-fast: install
	$(PY) -m pytest -n 2 -q -m "not slow and not orekit"

train: install
	$(PY) train.py

evaluate: install
	$(PY) evaluate.py

benchmark: install
	$(PY) benchmarks/bench_propagator.py

docs: install
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
