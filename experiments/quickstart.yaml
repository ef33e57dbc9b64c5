# The first thing to try: trains in about 6 minutes on a 2-core laptop (two seeds at once).
# The tuned binary experiment (the paper's task with a lost penalty, a smaller starting policy
# noise, a faster delta-V curriculum and faster PPO settings; see tuned_binary.yaml) on two seeds
# for half its env steps.
name: quickstart
description: tuned_binary, two seeds of 1 M env steps.
extends: tuned_binary.yaml

training:
  timesteps: 1000000
  seeds: [0, 1]
