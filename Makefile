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

# Two workers; --dist loadscope keeps a module's tests on one worker, so a module-scoped
# fixture (a batch of smoke runs) runs once. TEST_WORKERS=0 runs them in this process.
TEST_WORKERS ?= 2
test: setup
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadscope $(ARGS)

tables: setup
	$(PY) -m analysis tables $(ARGS)

figures: setup
	$(PY) -m analysis figures $(ARGS)

# Publish into analysis/results/, which holds every published run of every protocol: the
# compact results of the finished runs, then their tables and figures (per group of tables the
# most faithful protocol present: paper over quick) and, in tables_quick/ and figures_quick/,
# the same built from the quick runs only. What a fresh clone's `make tables` and
# `make figures` regenerate. The report's quotes are refreshed in the same step: exporting
# without it leaves a stale quote that `make test` rejects.
RESULTS := analysis/results
define publish
	$(PY) -m analysis tables --runs $(RESULTS) --out $(RESULTS)/tables
	$(PY) -m analysis tables --runs $(RESULTS) --protocol quick --out $(RESULTS)/tables_quick
	$(PY) -m analysis figures --runs $(RESULTS) --out $(RESULTS)/figures
	$(PY) -m analysis figures --runs $(RESULTS) --protocol quick --out $(RESULTS)/figures_quick
	$(PY) -m analysis report
endef

# the finished runs under outputs/
results: setup
	$(PY) -m analysis export --runs outputs --out $(RESULTS)
	$(publish)

.PHONY: tables figures results

# The paper-protocol campaign's finished runs (launch/campaign.sh, docs/campaign.md): CAMPAIGN
# holds the campaign's sweep directories only (table1_navigation, fig7_head_init, ...).
CAMPAIGN ?= ../campaign/out
results-paper: setup
	$(PY) -m analysis export --runs $(CAMPAIGN) --out $(RESULTS)
	$(publish)

.PHONY: results-paper

# The launcher sweeps on real clusters (docs/scaling.md, "Testing the launchers"): a one-node
# SLURM cluster (slurm-wlm and munge from apt, needs root or sudo) and a Ray cluster (ray start
# --head) on this machine, brought up, tested (sweep, requeue, time limit, array parallelism,
# a killed Ray worker; and the joblib, submitit_local and local Ray sweeps) and stopped, by
# tests/cluster/run_scale.sh. In a venv of their own: the Ray launcher pins cloudpickle<3,
# which resolves to an older joblib than the main venv has. Not part of `make test`.
SCALE_VENV ?= .venv-scale
SCALE_STAMP := $(SCALE_VENV)/.installed-stamp

$(SCALE_STAMP): pyproject.toml
	test -x $(SCALE_VENV)/bin/python || python3 -m venv $(SCALE_VENV)
	$(SCALE_VENV)/bin/python -m pip install -q --upgrade pip
	$(SCALE_VENV)/bin/python -m pip install -q torch==2.13.0
	$(SCALE_VENV)/bin/python -m pip install -q -e '.[dev,ray]'
	touch $(SCALE_STAMP)

test-scale: $(SCALE_STAMP)
	bash tests/cluster/run_scale.sh $(SCALE_VENV) $(ARGS)

bench: setup
	$(PY) -m bench $(ARGS)

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# Fault injection on smoke runs (launch/faults.py): SIGKILL, SIGTERM, corrupt and planted
# checkpoints, two processes, a full disk (a tmpfs, as root); prints case/expected/observed.
faults: setup
	$(PY) launch/faults.py $(ARGS)

.PHONY: faults

# Mutation testing (docs/mutation.md): mutmut 3 mutates the learning-signal modules listed in
# pyproject's [tool.mutmut] and runs, for each mutant, the fast unit tests that reach it; then
# prints the kill rate per module. Not part of `make test` (about 10 minutes here on one core).
# MUTATION_JOBS workers (one: the machine is shared); ARGS picks mutants, e.g.
# ARGS='"dacorl.policy.*"'. Results stay in mutants/ (`.venv/bin/mutmut browse` to inspect).
MUTATION_JOBS ?= 1
MUTATION_STAMP := $(VENV)/.mutation-stamp

$(MUTATION_STAMP): $(STAMP)
	$(PY) -m pip install -q -e '.[dev,mutation]'
	touch $(MUTATION_STAMP)

define MUTATION_REPORT
import collections, json, pathlib
from mutmut.stats import status_by_exit_code as status
detected = {"killed", "timeout", "caught by type check"}
rows = collections.defaultdict(lambda: [0, 0, []])
for meta in sorted(pathlib.Path("mutants").rglob("*.py.meta")):
    module = str(meta.relative_to("mutants"))[: -len(".meta")]
    for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
        if code is None:  # not run: outside the ARGS selection
            continue
        row = rows[module]
        row[1] += 1
        if status[code] in detected:
            row[0] += 1
        else:
            row[2].append(f"{name}: {status[code]}")
k_all, n_all = sum(r[0] for r in rows.values()), sum(r[1] for r in rows.values())
print(f"\n{'module':30} {'killed':>7} {'mutants':>8} {'rate':>7}")
for module, (k, n, _) in sorted(rows.items()):
    print(f"{module:30} {k:7d} {n:8d} {100 * k / n:6.1f}%")
print(f"{'all':30} {k_all:7d} {n_all:8d} {100 * k_all / max(n_all, 1):6.1f}%")
left = [s for r in rows.values() for s in r[2]]
print(f"\n{len(left)} not killed (reasons in docs/mutation.md):")
print("\n".join("  " + s for s in left))
endef
export MUTATION_REPORT

mutation: $(MUTATION_STAMP)
	rm -rf mutants && mkdir mutants
	OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \
	  $(VENV)/bin/mutmut run --max-children $(MUTATION_JOBS) $(ARGS) > mutants/run.log 2>&1 \
	  || (tail -c 3000 mutants/run.log; exit 1)
	@$(PY) -c "$$MUTATION_REPORT"

.PHONY: mutation

clean:
	rm -rf $(VENV) $(SCALE_VENV) .pytest_cache

# A screenshot of a recording in rerun's web viewer as a browser shows it (tools/viewer_shot.py:
# headless Debian `chromium`, everything on 127.0.0.1): RUN=<run dir or .rrd> [OUT=shot.png].
# Its check, not in `make test`: .venv/bin/python -m pytest -m scale tests/dacorl/tracking/test_viewer_browser.py
viewer-shot: setup
	@test -n "$(RUN)" || { echo "usage: make viewer-shot RUN=<run dir or .rrd> [OUT=shot.png]"; exit 2; }
	$(PY) tools/viewer_shot.py $(RUN) $(if $(OUT),-o $(OUT)) $(ARGS)

.PHONY: viewer-shot
