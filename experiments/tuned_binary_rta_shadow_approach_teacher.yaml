# Issue 10's aim with the two changes that each halved a seed's crashes alone, together: the range
# and range rate in the observation (tuned_binary_rta_shadow_approach: 1.6 % of 2,000 episodes,
# seed 0 0.8 %) and the filter as a teacher at weight 1 (tuned_binary_rta_shadow_teacher: seed 0
# 1.6 % against 3.3 %). Shadow mode and the -0.1 per N penalty as in both; nothing else changed.
# Trained into runs/row_shadow and evaluated alone and guarded (100 episodes per seed) by
# `make safety-shadow-tuned_binary_rta_shadow_approach_teacher`, alone on 1,000 per seed by
#   .venv/bin/corl-inspect evaluate runs/row_shadow/tuned_binary_rta_shadow_approach_teacher --episodes 1000
# (docs/results.md, "Safety"; 2026-12-22: seeds 0-1 trained first, 2-5 after them with --resume --seeds,
# 6-9 stopped near their start; the make target goes on from their checkpoints).
name: tuned_binary_rta_shadow_approach_teacher
description: tuned_binary_rta_shadow_approach with the filter teaching its allowed force (imitation weight 1).
extends: tuned_binary_rta_shadow_approach.yaml

algorithm:
  imitation: {filter: rta, weight: 1.0}

training:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
