# A tiny experiment for tests and a first look: few points, short episodes, small batches.
name: smoke
description: inspection_binary shrunk to train a couple of iterations in seconds.
extends: inspection_binary.yaml

env:
  simulator: {num_points: 20}
  dones:
    timeout: {steps: 60}
  rewards:
    delta_v: {weight: 0.01}   # start above the floor, so the curriculum visibly moves it

algorithm:
  train_batch_size: 240
  minibatch_size: 120
  num_epochs: 2
  hidden: [32, 32]
  num_envs_per_env_runner: 4

training:
  timesteps: 480
  seeds: [0]
  checkpoint_every: 1
  keep_checkpoints: 2
  evaluation: {every: 1, episodes: 2, seed: 7}
  curricula:
    delta_v_weight: {block_steps: 120, step: 0.001}
