# The first thing to try: trains in about 15 minutes on a 2-core laptop (two seeds at once).
# The paper's task and rewards, with throughput-minded PPO settings, and a penalty for leaving
# (> 800 m), so that a policy cannot stop paying for fuel by flying away.
name: quickstart
description: inspection_binary with faster PPO settings and a penalty for getting lost.
extends: inspection_binary.yaml

env:
  rewards:
    lost: {plugin: done_reward, done: lost, value: -1.0}

algorithm:
  lr: 3.0e-4
  train_batch_size: 4000
  minibatch_size: 500
  num_epochs: 10
  num_envs_per_env_runner: 16

training:
  timesteps: 1000000
  seeds: [0, 1]
  checkpoint_every: 25
  evaluation: {every: 10}
