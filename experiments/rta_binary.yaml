# The paper's binary setup with the run-time-assurance filter in the loop (issue 10):
# every step's thrust passes through the filter, which keeps the deputy outside 15 m, inside
# 800 m and under the speed limit 0.2 m/s + 2n |p| (docs/safety.md).
name: rta_binary
description: inspection_binary with the inspection RTA filter between the thrusters and the simulator.
extends: inspection_binary.yaml

env:
  filters: !include parts/rta.yaml
