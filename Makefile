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

# Train, evaluate and draw the quickstart preset, and copy the small result files that
# docs/results.md shows into results/quickstart/ (about 10 minutes on 2 cores).
.PHONY: quickstart-results
quickstart-results: install
	rm -rf runs/quickstart
	$(VENV)/bin/corl-inspect train experiments/quickstart.yaml --output runs
	$(VENV)/bin/corl-inspect evaluate runs/quickstart --episodes 100
	$(VENV)/bin/corl-inspect report runs/quickstart --episodes 0 1
	mkdir -p results/quickstart
	cp runs/quickstart/eval/summary.md runs/quickstart/eval/summary.json runs/quickstart/eval/episodes.csv \
	   runs/quickstart/report/eval_curves.png runs/quickstart/report/curricula.png \
	   runs/quickstart/report/episode_seed0_start*.png runs/quickstart/report/episode_seed0_start0.gif results/quickstart/
	for s in 0 1; do cp runs/quickstart/seed_$$s/progress.csv results/quickstart/progress_seed$$s.csv; done
