# Issue 10, row (b) without a penalty, at full scale for the binary model: the filter in the loop
# during training and nothing paid for its corrections, 10 seeds x 2 M env steps. The recipe is
# quickstart_rta's (at the quickstart's scale such a policy leaves the flying to the filter: alone
# it is lost in 99 % of its episodes; docs/results.md, "Safety"), at full-scale seeds and budget.
# With the penalty: tuned_binary_rta_penalty.yaml.
name: tuned_binary_rta
description: quickstart_rta at full scale, ten seeds of 2 M env steps.
extends: quickstart_rta.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
