# corl-inspect: `make setup` installs everything into .venv/ and runs the main job; `make test` runs the tests.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup install test benchmark

setup: install
	$(VENV)/bin/corl-inspect rollout experiments/inspection_binary.yaml --episodes 16
	rm -rf runs/setup
	$(VENV)/bin/corl-inspect train experiments/smoke.yaml --seeds 0 1 --output runs/setup
	$(VENV)/bin/corl-inspect evaluate runs/setup/smoke --episodes 10

install: $(STAMP)

# torch first, pinned: its CPU build lies on this machine's disk, and a bare `torch` would pull
# several GB of CUDA wheels. The package then asks for a range that 2.13.0 satisfies.
$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

test: install
	$(PY) -m pytest

benchmark: install
	taskset -c 0 $(PY) benchmarks/env_throughput.py
