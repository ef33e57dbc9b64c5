# Issue 10's aim at full scale, the recipe that came closest at the quickstart's (2.0 % crash
# alone, nothing lost; docs/results.md, "Safety"): shadow mode with the penalty on the proposed
# correction growing from -0.1 to -0.5 per N on a curriculum, ten seeds of 2 M env steps.
# `make safety-shadow-tuned_binary_rta_shadow_growing` trains it into runs/row_shadow (going on
# from its checkpoints) and evaluates it alone and guarded.
name: tuned_binary_rta_shadow_growing
description: ablation_quickstart_rta_shadow_growing at full scale, ten seeds of 2 M env steps.
extends: ablation_quickstart_rta_shadow_growing.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
