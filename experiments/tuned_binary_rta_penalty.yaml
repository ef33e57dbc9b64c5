# Issue 10, row (b) at full scale for the binary model: the filter in the loop during training and
# a penalty on its corrections, 10 seeds x 2 M env steps. The recipe is quickstart_rta_penalty's,
# at the full-scale seeds and budget (the Blinn-Phong sibling is tuned_blinn_phong_rta_penalty).
name: tuned_binary_rta_penalty
description: quickstart_rta_penalty at full scale, ten seeds of 2 M env steps.
extends: quickstart_rta_penalty.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
