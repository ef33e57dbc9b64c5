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
	$(PY) -m pip install --quiet -e ".[test,sb3]"
	touch $(STAMP)

# two workers (pytest-xdist): most of a training test's time is Ray and trial start-up waiting on
# one core, so two at once fill the second; tests that start Ray head nodes share one worker
# (their xdist_group). `$(PY) -m pytest tests/x.py` alone runs in one process.
test: install
	$(PY) -m pytest -n 2 --dist loadgroup

benchmark: install
	taskset -c 0 $(PY) benchmarks/env_throughput.py

# $(call results,EXPERIMENT,TRAIN_ARGS): train experiments/EXPERIMENT.yaml into runs/, then
# $(call evaluated,EXPERIMENT): evaluate it (100 episodes per seed), draw it, and copy the small
# files docs/results.md shows into results/EXPERIMENT/ (never checkpoints). TRAIN_ARGS is added
# to every train command, e.g. TRAIN_ARGS="--address 127.0.0.1:6390" for a Ray cluster.
define results
	rm -rf runs/$(1)
	$(VENV)/bin/corl-inspect train experiments/$(1).yaml --output runs $(2) $(TRAIN_ARGS)
	$(call evaluated,$(1))
endef

define evaluated
	$(VENV)/bin/corl-inspect evaluate runs/$(1) --episodes 100
	$(VENV)/bin/corl-inspect report runs/$(1) --episodes 0 1
	rm -rf results/$(1) && mkdir -p results/$(1)
	cp runs/$(1)/eval/summary.md runs/$(1)/eval/summary.json runs/$(1)/eval/episodes.csv \
	   runs/$(1)/report/*_curves.png runs/$(1)/report/curricula.png \
	   runs/$(1)/report/episode_seed0_start*.png runs/$(1)/report/episode_seed0_start0.gif results/$(1)/
	for d in runs/$(1)/seed_*; do cp $$d/progress.csv results/$(1)/progress_$${d##*/}.csv; done
	cp runs/$(1)/seed_0/run_info.json results/$(1)/run_info_seed_0.json
endef

# `make results-EXPERIMENT` for any file under experiments/; the paper's own settings run
# PAPER_TIMESTEPS env steps per seed on 5 seeds (its 10 M x 10 seeds is about 28 hours on 2 cores:
# `make results-inspection_binary PAPER_TIMESTEPS=10000000 PAPER_SEEDS="0 1 2 3 4 5 6 7 8 9"`).
PAPER_TIMESTEPS ?= 100000
PAPER_SEEDS ?= 0 1 2 3 4
TRAIN_ARGS_inspection_binary = --timesteps $(PAPER_TIMESTEPS) --seeds $(PAPER_SEEDS)
TRAIN_ARGS_inspection_blinn_phong = $(TRAIN_ARGS_inspection_binary)
results-%: install
	$(call results,$*,$(TRAIN_ARGS_$*))

# The quickstart preset (about 6 minutes of training on 2 cores, both seeds at once).
.PHONY: quickstart-results
quickstart-results: results-quickstart

# Everything docs/results.md shows but the ablations (about 7 hours on 2 cores, run one after another).
REPRODUCE := quickstart quickstart_blinn_phong quickstart_rta quickstart_rta_penalty quickstart_blinn_phong_rta_penalty tuned_binary tuned_blinn_phong tuned_blinn_phong_rta_penalty tuned_binary_rta_penalty inspection_binary inspection_blinn_phong
.PHONY: reproduce compare-results safety-results
reproduce: $(addprefix results-,$(REPRODUCE))
	$(MAKE) compare-results safety-results

# $(call evaluated_into,RUN,NAME,ARGS): evaluate RUN (100 episodes per seed) into results/safety/NAME
# (its summary and episodes; RUN's own eval/ is left as it was)
define evaluated_into
	rm -rf results/safety/$(2)
	$(VENV)/bin/corl-inspect evaluate $(1) --episodes 100 $(3) --output results/safety/$(2)
endef
# $(call progress_into,RUN,NAME): what training wrote of each seed of RUN (progress.csv and
# run_info.json: steps, curves, git revision) into results/safety/NAME, beside its evaluation
define progress_into
	for d in $(1)/seed_*; do cp $$d/progress.csv results/safety/$(2)/progress_$${d##*/}.csv && \
	  cp $$d/run_info.json results/safety/$(2)/run_info_$${d##*/}.json || exit 1; done
endef
# docs/results.md, "Safety": each quickstart policy evaluated the other way round, the RTA filter
# added to the policies trained without it and switched off for those trained with it (100
# episodes per seed each); the runs' own eval/ stays as it was.
define other_way
	$(if $(3),,$(error other_way needs the results folder's name))
	$(call evaluated_into,runs/$(1),$(3),--set $(2))
endef
safety-results: install
	$(call other_way,quickstart,env.filters=@experiments/parts/rta.yaml,quickstart_with_rta)
	$(call other_way,quickstart_blinn_phong,env.filters=@experiments/parts/rta.yaml,quickstart_blinn_phong_with_rta)
	$(call other_way,quickstart_rta,env.filters.rta.enabled=false,quickstart_rta_without_rta)
	$(call other_way,quickstart_rta_penalty,env.filters.rta.enabled=false,quickstart_rta_penalty_without_rta)
	$(call other_way,quickstart_blinn_phong_rta_penalty,env.filters.rta.enabled=false,quickstart_blinn_phong_rta_penalty_without_rta)
	$(call other_way,tuned_blinn_phong_rta_penalty,env.filters.rta.enabled=false,tuned_blinn_phong_rta_penalty_without_rta)
	$(call other_way,tuned_binary_rta_penalty,env.filters.rta.enabled=false,tuned_binary_rta_penalty_without_rta)

# Issue 10, row (a): the tuned policies, trained without the filter (10 seeds x 2 M env steps,
# into runs/row_a, going on from its checkpoints if a run is there), evaluated without the RTA
# filter and with it added (100 episodes per seed each), into results/safety/<experiment>_10_seeds
# and <experiment>_10_seeds_with_rta. About 3.5 hours per model on 2 cores (one model:
# `make safety-row-a-tuned_blinn_phong`; safety-row-a runs the two one after the other).
ROW_A_SEEDS ?= 0 1 2 3 4 5 6 7 8 9
define row_a
	$(VENV)/bin/corl-inspect train experiments/$(1).yaml --seeds $(ROW_A_SEEDS) --output runs/row_a \
	  $$([ -d runs/row_a/$(1) ] && echo --resume) $(TRAIN_ARGS)
	$(call evaluated_into,runs/row_a/$(1),$(1)_10_seeds,)
	$(call progress_into,runs/row_a/$(1),$(1)_10_seeds)
	$(call evaluated_into,runs/row_a/$(1),$(1)_10_seeds_with_rta,--set env.filters=@experiments/parts/rta.yaml)
endef
.PHONY: safety-row-a
safety-row-a: install
	$(call row_a,tuned_binary)
	$(call row_a,tuned_blinn_phong)
safety-row-a-%: install
	$(call row_a,$*)

# $(call trained_and_evaluated,EXPERIMENT,RUNS,OTHER,SET[,BOTH]): EXPERIMENT trained into RUNS (10
# seeds x 2 M env steps, going on from its checkpoints if a run is there, so a study stopped by the
# end of a session carries on), evaluated as trained into results/safety/EXPERIMENT (with each
# seed's progress) and with --set SET into results/safety/OTHER (100 episodes per seed each);
# BOTH: evaluate options given to both evaluations.
define trained_and_evaluated
	$(VENV)/bin/corl-inspect train experiments/$(1).yaml --output $(2) \
	  $$([ -d $(2)/$(1) ] && echo --resume) $(TRAIN_ARGS)
	$(call evaluated_into,$(2)/$(1),$(1),$(5))
	$(call progress_into,$(2)/$(1),$(1))
	$(call evaluated_into,$(2)/$(1),$(3),$(5) --set $(4))
endef
# Issue 10, row (b): the filter in the loop during training, into runs/row_b, evaluated as trained
# and with the filter switched off (<experiment>_without_rta). About 2 hours of both cores per
# model here: `make safety-row-b-tuned_binary_rta`, `make safety-row-b-tuned_blinn_phong_rta`.
safety-row-b-%: install
	$(call trained_and_evaluated,$*,runs/row_b,$*_without_rta,env.filters.rta.enabled=false)
# Issue 10's aim at full scale: the shadow-mode recipe, into runs/row_shadow, evaluated as trained
# (the policy alone) and with the filter guarding (<experiment>_with_rta). About 2 hours of both
# cores here: `make safety-shadow-tuned_binary_rta_shadow`; the growing penalty's:
# `make safety-shadow-tuned_binary_rta_shadow_growing`.
safety-shadow-%: install
	$(call trained_and_evaluated,$*,runs/row_shadow,$*_with_rta,env.filters.rta.shadow=false)
# Issue 10's aim with a braking margin: trained against a wider crash radius than the paper's,
# into runs/row_shadow, evaluated alone and guarded against the paper's 15 m (the crash buffer
# 5 m): `make safety-margin-tuned_binary_rta_shadow_margin` (two seeds: TRAIN_ARGS="--seeds 0 1").
PAPER_CRASH := --set env.dones.crash.buffer=5.0
safety-margin-%: install
	$(call trained_and_evaluated,$*,runs/row_shadow,$*_with_rta,env.filters.rta.shadow=false,$(PAPER_CRASH))

# Issue 10, row (a) for Blinn-Phong finished in parts: seeds 0-7 are in results/safety/
# tuned_blinn_phong_seeds_0_7{,_with_rta} (2026-12-17); this trains seeds 8 and 9 apart (about 25
# minutes on 2 cores), evaluates them both ways and pools all ten into
# results/safety/tuned_blinn_phong_10_seeds{,_with_rta} (docs/evaluation.md, "pooled").
ROW_A_REST := runs/row_a_seeds_8_9/tuned_blinn_phong
.PHONY: safety-row-a-blinn-phong-rest
safety-row-a-blinn-phong-rest: install
	$(VENV)/bin/corl-inspect train experiments/tuned_blinn_phong.yaml --seeds 8 9 --output runs/row_a_seeds_8_9 \
	  $$([ -d $(ROW_A_REST) ] && echo --resume) $(TRAIN_ARGS)
	$(call evaluated_into,$(ROW_A_REST),tuned_blinn_phong_seeds_8_9,)
	$(call evaluated_into,$(ROW_A_REST),tuned_blinn_phong_seeds_8_9_with_rta,--set env.filters=@experiments/parts/rta.yaml)
	$(VENV)/bin/corl-inspect pool results/safety/tuned_blinn_phong_seeds_0_7 results/safety/tuned_blinn_phong_seeds_8_9 \
	  --output results/safety/tuned_blinn_phong_10_seeds
	$(call progress_into,runs/row_a_seeds_0_7/tuned_blinn_phong,tuned_blinn_phong_10_seeds)
	$(call progress_into,$(ROW_A_REST),tuned_blinn_phong_10_seeds)
	$(VENV)/bin/corl-inspect pool results/safety/tuned_blinn_phong_seeds_0_7_with_rta \
	  results/safety/tuned_blinn_phong_seeds_8_9_with_rta --output results/safety/tuned_blinn_phong_10_seeds_with_rta

# Issue 16, "time to result": both models trained until each seed's in-training evaluation meets
# the bar (experiments/time_to_result_*.yaml), evaluated, drawn, and where each seed met it. Both
# as one Tune run, Blinn-Phong's seeds queued first: they run longer, and binary's short ones then
# fill the cores at the end (docs/performance.md, "Time to result").
.PHONY: time-to-result
time-to-result: install
	rm -rf runs/time_to_result_binary runs/time_to_result_blinn_phong runs/time_to_result_binary+time_to_result_blinn_phong
	$(VENV)/bin/corl-inspect train experiments/time_to_result_blinn_phong.yaml \
	   --with experiments/time_to_result_binary.yaml --output runs $(TRAIN_ARGS_time_to_result) $(TRAIN_ARGS)
	$(call evaluated,time_to_result_binary)
	$(call evaluated,time_to_result_blinn_phong)
	$(PY) benchmarks/time_to_result.py --binary runs/time_to_result_binary --blinn-phong runs/time_to_result_blinn_phong

# An ablation row through a grid (docs/training.md, "A grid of settings"): both variants trained as
# one Tune run, each evaluated, then one table (about 15 minutes on 2 cores).
.PHONY: ablation-quickstart_deadband
ablation-quickstart_deadband: install
	$(VENV)/bin/corl-inspect train experiments/ablation_quickstart_deadband.yaml --output runs
	$(VENV)/bin/corl-inspect evaluate runs/ablation_quickstart_deadband --episodes 100
	$(VENV)/bin/corl-inspect compare runs/ablation_quickstart_deadband --output runs/ablation_quickstart_deadband_compare
	rm -rf results/ablations/quickstart_deadband_grid && mkdir -p results/ablations/quickstart_deadband_grid
	cp runs/ablation_quickstart_deadband/grid.json runs/ablation_quickstart_deadband_compare/compare.md \
	   runs/ablation_quickstart_deadband_compare/*_curves.png results/ablations/quickstart_deadband_grid/
	for v in runs/ablation_quickstart_deadband/*/eval; do n=$$(basename $$(dirname $$v)); \
	   case $$n in *@*) continue;; esac; cp $$v/summary.md results/ablations/quickstart_deadband_grid/summary_$$n.md; done

# Issue 16's check of the incremental cluster method: it and the quickstart on the same four seeds,
# evaluated and compared (about 50 minutes on 2 cores).
.PHONY: ablation-quickstart_incremental_cluster
ablation-quickstart_incremental_cluster: install
	$(VENV)/bin/corl-inspect train experiments/ablation_quickstart_incremental_cluster.yaml --output runs
	$(VENV)/bin/corl-inspect evaluate runs/ablation_quickstart_incremental_cluster --episodes 100
	$(VENV)/bin/corl-inspect train experiments/quickstart.yaml --seeds 0 1 2 3 --output runs/quickstart_4_seeds
	$(VENV)/bin/corl-inspect evaluate runs/quickstart_4_seeds/quickstart --episodes 100
	$(VENV)/bin/corl-inspect compare runs/ablation_quickstart_incremental_cluster runs/quickstart_4_seeds/quickstart \
	   --output runs/ablation_quickstart_incremental_cluster_compare

# Issue 10's aim (a policy that flies safely without the filter): the filter in shadow mode during
# training, the penalty on the correction it would have made (-0.1 and -1 per N), each evaluated
# with the filter guarding and alone (about 30 minutes on 2 cores).
# $(call shadow_ablation,RUN,TRAIN_ARGS,RESULTS[,EXPERIMENT,GUARDED,ALONE]): EXPERIMENT (default
# ablation_quickstart_rta_shadow) trained into runs/RUN, evaluated with the --set GUARDED (default
# env.filters.rta.shadow=false) and ALONE (default: as trained) into results/ablations/RESULTS.
define shadow_ablation
	$(if $(3),,$(error shadow_ablation needs the results folder's name))
	$(VENV)/bin/corl-inspect train experiments/$(or $(4),ablation_quickstart_rta_shadow).yaml --output runs $(2)
	$(VENV)/bin/corl-inspect evaluate runs/$(1) --episodes 100 --set $(or $(5),env.filters.rta.shadow=false)
	rm -rf results/ablations/$(3) && mkdir -p results/ablations/$(3)/with_rta results/ablations/$(3)/alone
	cp runs/$(1)/eval/summary.md runs/$(1)/eval/summary.json runs/$(1)/eval/episodes.csv results/ablations/$(3)/with_rta/
	$(VENV)/bin/corl-inspect evaluate runs/$(1) --episodes 100 $(if $(6),--set $(6))
	cp runs/$(1)/eval/summary.md runs/$(1)/eval/summary.json runs/$(1)/eval/episodes.csv results/ablations/$(3)/alone/
	cp runs/$(1)/seed_0/experiment.yaml runs/$(1)/seed_0/run_info.json results/ablations/$(3)/
	for s in 0 1; do cp runs/$(1)/seed_$$s/progress.csv results/ablations/$(3)/progress_seed_$$s.csv; done
endef
.PHONY: ablation-quickstart_rta_shadow ablation-quickstart_rta_weaning
ablation-quickstart_rta_shadow: install
	$(call shadow_ablation,ablation_quickstart_rta_shadow,,quickstart_rta_shadow)
	$(call shadow_ablation,ablation_quickstart_rta_shadow_1,--set env.rewards.meddling.weight=-1.0 \
	   --set name=ablation_quickstart_rta_shadow_1,quickstart_rta_shadow_1)
# The weight between the two: -0.3 per N the filter would have corrected (2026-12-18).
.PHONY: ablation-quickstart_rta_shadow_0.3
ablation-quickstart_rta_shadow_0.3: install
	$(call shadow_ablation,ablation_quickstart_rta_shadow_0_3,--set env.rewards.meddling.weight=-0.3 \
	   --set name=ablation_quickstart_rta_shadow_0_3,quickstart_rta_shadow_0.3)
# Shadow mode at -0.1 per N with an entropy bonus of 0.01 (advantages are standardised): the policy's noise (std about 0.02 N/N at the
# end of training) is too small to find the hard braking that its early crashes need (2026-12-18).
.PHONY: ablation-quickstart_rta_shadow_entropy
ablation-quickstart_rta_shadow_entropy: install
	$(call shadow_ablation,ablation_quickstart_rta_shadow_entropy,--set algorithm.entropy_coeff=0.01 \
	   --set name=ablation_quickstart_rta_shadow_entropy,quickstart_rta_shadow_entropy)
# A penalty that grows with the curriculum: -0.1 to -0.5 per N while the episodes inspect well.
.PHONY: ablation-quickstart_rta_shadow_growing
ablation-quickstart_rta_shadow_growing: install
	$(call shadow_ablation,ablation_quickstart_rta_shadow_growing,,quickstart_rta_shadow_growing,ablation_quickstart_rta_shadow_growing)
# Weaning: the filter guards every episode at first; a share of the episodes that grows with the
# policy's inspection (filters.rta.shadow_fraction on a curriculum) flies in shadow mode.
ablation-quickstart_rta_weaning: install
	$(call shadow_ablation,ablation_quickstart_rta_weaning,,quickstart_rta_weaning,ablation_quickstart_rta_weaning,\
	   env.filters.rta.shadow_fraction=0.0,env.filters.rta.shadow_fraction=1.0)

# One table and overlaid curves of the tuned and the paper-settings runs, beside the paper's rows.
COMPARE := tuned_binary tuned_blinn_phong inspection_binary inspection_blinn_phong
compare-results: install
	$(VENV)/bin/corl-inspect compare $(addprefix runs/,$(COMPARE)) --reference results/paper.yaml --output runs/compare
	rm -rf results/compare && mkdir -p results/compare
	cp runs/compare/compare.md runs/compare/*_curves.png results/compare/
