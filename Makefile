# Two commands set everything up on a fresh clone: `make train` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
ARGS ?=

.PHONY: setup train test test-scale bench lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# the CPU wheel first: pyproject's torch range then needs nothing more
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

train: setup
	$(PY) launch/train.py $(ARGS)

test: setup
	$(PY) -m pytest -q $(ARGS)

tables: setup
	$(PY) -m analysis tables $(ARGS)

figures: setup
	$(PY) -m analysis figures $(ARGS)

# Publish: the compact results of the finished runs under outputs/ into analysis/results/, and
# the tables and figures made from them (what a fresh clone's `make tables` regenerates).
results: setup
	$(PY) -m analysis export --runs outputs --out analysis/results
	$(PY) -m analysis tables --runs analysis/results --out analysis/results/tables
	$(PY) -m analysis figures --runs analysis/results --out analysis/results/figures
	$(PY) -m analysis report

.PHONY: tables figures results

# The launcher sweeps (submitit_local, a local Ray) in a venv of their own: the Ray launcher
# pins cloudpickle<3, which resolves to an older joblib than the main venv has.
SCALE_VENV ?= .venv-scale
SCALE_STAMP := $(SCALE_VENV)/.installed-stamp

$(SCALE_STAMP): pyproject.toml
	test -x $(SCALE_VENV)/bin/python || python3 -m venv $(SCALE_VENV)
	$(SCALE_VENV)/bin/python -m pip install -q --upgrade pip
	$(SCALE_VENV)/bin/python -m pip install -q torch==2.13.0
	$(SCALE_VENV)/bin/python -m pip install -q -e '.[dev,ray]'
	touch $(SCALE_STAMP)

test-scale: $(SCALE_STAMP)
	$(SCALE_VENV)/bin/python -m pytest -q -p no:cacheprovider -m 'scale or not scale' tests/test_launchers.py $(ARGS)

bench: setup
	$(PY) -m dacorl.bench $(ARGS)

lint: setup
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) $(SCALE_VENV) .pytest_cache
