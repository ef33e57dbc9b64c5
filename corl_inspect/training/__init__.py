"""Training with RLlib PPO: the env inside RLlib, the curricula, in-training evaluation, seed sweeps."""
