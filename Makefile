# Two commands set everything up on a fresh machine: `make run` and `make test`.
# Each target installs what it needs (the package and the extras its commands import).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
RL_TP := $(VENV)/bin/rl-tp
STAMP := $(VENV)/.installed

.PHONY: install run lint test analyze notebook bench clean

ifneq ($(filter analyze notebook,$(MAKECMDGOALS)),)
ifeq ($(STUDY),)
$(error STUDY is not set: make $(firstword $(filter analyze notebook,$(MAKECMDGOALS))) STUDY=results/<study folder>, e.g. the `results:` line `make run` printed)
endif
endif

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# torch is installed first, on its own, so pip takes the local CPU build (torch==2.13.0)
# instead of resolving a CUDA build from the index; pyproject.toml accepts a range.
# pip would compile every installed module to bytecode one file after another (about 55 of the
# install's 100 CPU-seconds here); --no-compile, then one compileall on every core, does the same
# work in about half the wall time. Like pip, it skips the files it cannot compile (torch ships
# one written for Python 3.12 only) and keeps quiet about the warnings of old example files.
PIP_INSTALL := $(PY) -m pip install --quiet --no-compile
COMPILE := $(PY) -W ignore::SyntaxWarning -c "import compileall, sys; compileall.compile_dir(sys.argv[1], quiet=2, workers=0)" $(VENV)/lib
$(STAMP): pyproject.toml | $(PY)
	$(PIP_INSTALL) torch==2.13.0
	$(PIP_INSTALL) -e .
	$(COMPILE)
	touch $(STAMP)

# One stamp per extra: `$(VENV)/.extra-analysis` installs '.[analysis]', and so on.
# Box2D 2.3.10 builds from source with swig, which must be on PATH before pip builds it.
# The package comes with its extras in one pip call (one resolution, not two: 76 s instead of 89 s
# on a fresh venv beside a study), torch first as above; the base install's stamp is then up to date too.
$(VENV)/.extra-%: pyproject.toml | $(PY)
	$(PIP_INSTALL) torch==2.13.0
	$(if $(filter all box2d,$*),$(PIP_INSTALL) swig)
	$(PIP_INSTALL) -e '.[$*]'
	$(COMPILE)
	touch $(STAMP) $@

install: $(STAMP)

run: $(STAMP)
	$(RL_TP) tune tune_configs/quickstart.yaml --name quickstart-$$(date +%Y%m%d-%H%M%S)

# ruff (configured in pyproject.toml): the linter, then a check that the code is formatted
# (`$(VENV)/bin/ruff format rl_tp tests benchmarks` formats it). `make test` runs it first.
LINT_PATHS := rl_tp tests benchmarks
lint: $(VENV)/.extra-test
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)

# Two pytest-xdist workers; tests that share a fixture stay on one worker (tests/conftest.py).
# PYTEST_ARGS= (empty) runs the suite serially, PYTEST_ARGS='-n 2 --dist loadgroup -x' stops at the first failure.
# --durations=25 ends the log with the 25 slowest tests: where the suite's time budget goes (docs/testing.md).
PYTEST_ARGS ?= -n 2 --dist loadgroup --no-loadscope-reorder --durations=25
test: $(VENV)/.extra-all
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/ruff format --check $(LINT_PATHS)
	$(PY) -m pytest -q $(PYTEST_ARGS)

# make analyze STUDY=results/quickstart-<date>: figures and summary into STUDY/analysis/.
analyze: $(VENV)/.extra-analysis
	$(RL_TP) analyze '$(STUDY)'

# make notebook STUDY=...: executes notebooks/analysis.ipynb on the study; the executed copy is STUDY/analysis/analysis.ipynb.
notebook: $(VENV)/.extra-notebook
	mkdir -p '$(abspath $(STUDY))/analysis'
	RL_TP_STUDY='$(abspath $(STUDY))' $(VENV)/bin/jupyter nbconvert --to notebook --execute notebooks/analysis.ipynb \
		--output-dir '$(abspath $(STUDY))/analysis' --output analysis.ipynb

# The benchmark suite (about two hours on a 2-core machine; benchmarks/RESULTS.md has the latest figures).
bench: $(VENV)/.extra-bench
	$(RL_TP) bench

clean:
	rm -rf $(VENV)
