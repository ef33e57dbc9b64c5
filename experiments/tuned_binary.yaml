# The paper's task, trained to beat its delta-V in a fifth of its env steps (issue 5).
# Each change from inspection_binary.yaml was measured on its own (docs/results.md, "What each
# change did"):
#   - a -1 reward for getting lost (> 800 m): without it a policy learns to fly away to stop
#     paying for fuel;
#   - the policy's starting noise at std e^-1 (0.37 N) instead of RLlib's ~1 N: the delta-V penalty
#     no longer spends a million steps shrinking it;
#   - the delta-V curriculum four times faster (0.0002 per 1500 steps: w reaches 0.1 after about
#     a million steps instead of three);
#   - throughput-minded PPO: 16 vector-env copies, batch 4000, minibatch 500, 10 epochs, lr 3e-4.
name: tuned_binary
description: inspection_binary with a lost penalty, a smaller starting policy noise, a faster curriculum and faster PPO settings.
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
  initial_log_std: -1.0

training:
  timesteps: 2000000
  seeds: [0, 1, 2, 3, 4]
  checkpoint_every: 25
  evaluation: {every: 10}
  curricula:
    delta_v_weight: {step: 0.0002}
