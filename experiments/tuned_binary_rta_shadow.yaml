# Issue 10's aim at full scale (a policy trained with the filter that crashes in under 1 % of its
# episodes without it): the shadow-mode recipe of ablation_quickstart_rta_shadow (the policy's own
# force reaches the plant, -0.1 per N the filter would have corrected), 10 seeds x 2 M env steps.
# At the quickstart's scale it crashed alone in 2.5 %, the least of the recipes tried
# (docs/results.md, "Safety"). `make safety-shadow-tuned_binary_rta_shadow` trains it into
# runs/row_shadow (going on from its checkpoints) and evaluates it alone and guarded.
name: tuned_binary_rta_shadow
description: ablation_quickstart_rta_shadow at full scale, ten seeds of 2 M env steps.
extends: ablation_quickstart_rta_shadow.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
