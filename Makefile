# Two commands set everything up on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install run test bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# torch is installed first, on its own, so pip takes the local CPU build (torch==2.13.0)
# instead of resolving a CUDA build from the index.
$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet swig
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(PY) -m rl_tp.tune tune_configs/quickstart.yaml --name quickstart-$$(date +%Y%m%d-%H%M%S)

test: $(STAMP)
	$(PY) -m pytest -q

# The benchmark suite (about two hours on a 2-core machine; benchmarks/RESULTS.md has the latest figures).
bench: $(STAMP)
	$(PY) benchmarks/pommerman_speed.py
	$(PY) benchmarks/a3c_scaling.py
	$(PY) benchmarks/throughput.py
	$(PY) benchmarks/learning.py

clean:
	rm -rf $(VENV)
