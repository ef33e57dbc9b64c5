# An ablation of docs/results.md as one grid: the quickstart with and without a thruster deadband
# of 0.05 (the row `ablations/quickstart_deadband_0.05_seed_0` and the quickstart it changes), on
# seed 0: two variants x one seed, one Tune run (`make ablation-quickstart_deadband`).
name: ablation_quickstart_deadband
description: quickstart, thruster deadband 0 and 0.05, seed 0.
extends: quickstart.yaml

grid:
  env.actuators.thrusters.deadband: [0.0, 0.05]

training:
  seeds: [0]
