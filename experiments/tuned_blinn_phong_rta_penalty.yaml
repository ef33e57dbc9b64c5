# Issue 10, row (b) at full scale for the Blinn-Phong model: the filter in the loop during
# training and a penalty on its corrections, 10 seeds x 2 M env steps. The recipe is
# quickstart_blinn_phong_rta_penalty's (no thruster deadband: with the filter correcting every
# approach, the deadband's saving is not needed to meet the delta-V bar), at tuned_blinn_phong's
# seeds and budget.
name: tuned_blinn_phong_rta_penalty
description: quickstart_blinn_phong_rta_penalty at full scale, ten seeds of 2 M env steps.
extends: quickstart_blinn_phong_rta_penalty.yaml

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
