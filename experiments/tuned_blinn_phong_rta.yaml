# Issue 10, row (b) without a penalty, at full scale for the Blinn-Phong model: the filter in the
# loop during training and nothing paid for its corrections, 10 seeds x 2 M env steps. The
# quickstart_blinn_phong recipe with the filter (as tuned_blinn_phong_rta_penalty, without its
# penalty). With the penalty: tuned_blinn_phong_rta_penalty.yaml.
name: tuned_blinn_phong_rta
description: quickstart_blinn_phong with the RTA filter in the loop, ten seeds of 2 M env steps.
extends: quickstart_blinn_phong.yaml

env:
  filters: !include parts/rta.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
