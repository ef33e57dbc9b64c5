"""A minimal single-process PPO (CleanRL-style), the yardstick of `train_throughput.py`.

Same work as the RLlib run it is compared with: actor and critic MLPs of the same sizes (the
actor outputs mean and log-std, as RLlib's default Gaussian does), the same batch, minibatch and
epochs, clipped surrogate with a KL penalty and a clipped value loss, GAE. It steps the
experiment's vector env directly. Not part of the package: a measuring stick only.
"""
from __future__ import annotations

import time

import numpy as np
import torch
from torch import nn

from corl_inspect import make_env


def mlp(sizes, activation=nn.Tanh):
    layers = []
    for a, b in zip(sizes[:-2], sizes[1:-1]):
        layers += [nn.Linear(a, b), activation()]
    return nn.Sequential(*layers, nn.Linear(sizes[-2], sizes[-1]))


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int]) -> None:
        super().__init__()
        self.actor = mlp([obs_dim, *hidden, 2 * act_dim])
        self.critic = mlp([obs_dim, *hidden, 1])

    def dist(self, obs):
        mean, log_std = self.actor(obs).chunk(2, dim=-1)
        return torch.distributions.Normal(mean, log_std.clamp(-20, 20).exp())


def run(experiment, num_envs: int, batch: int, minibatch: int, epochs: int, iterations: int, seed: int = 0,
        **settings) -> float:
    """Env-steps per second over `iterations` PPO iterations (sampling and learning)."""
    loop = iterate(experiment, num_envs, batch, minibatch, epochs, seed, **settings)
    start, sampled = time.perf_counter(), 0
    for _ in range(iterations):
        sampled += next(loop)
    return sampled / (time.perf_counter() - start)


def iterate(experiment, num_envs: int, batch: int, minibatch: int, epochs: int, seed: int = 0,
            lr: float = 5e-5, gamma: float = 0.99, lam: float = 0.95, clip: float = 0.3, vf_clip: float = 10.0,
            kl_coeff: float = 0.2):
    """The PPO loop as a generator: each `next()` runs one iteration (sampling and learning) and
    gives the env steps it sampled (the set-up runs at the first `next()`)."""
    torch.manual_seed(seed)
    env = make_env(experiment, num_envs=num_envs, seed=seed)
    obs_dim, act_dim = env.single_observation_space.shape[0], env.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim, list(experiment.algorithm.hidden))
    optimiser = torch.optim.Adam(agent.parameters(), lr=lr)
    steps = batch // num_envs
    obs, _ = env.reset(seed=seed)
    restarted = np.zeros(num_envs, dtype=bool)  # this step is an autoreset, not a transition
    while True:
        buf_obs = torch.zeros(steps, num_envs, obs_dim)
        buf_act = torch.zeros(steps, num_envs, act_dim)
        buf_logp, buf_val, buf_rew, buf_done, buf_valid = (torch.zeros(steps, num_envs) for _ in range(5))
        with torch.no_grad():
            for t in range(steps):
                o = torch.as_tensor(obs)
                d = agent.dist(o)
                a = d.sample()
                buf_obs[t], buf_act[t], buf_logp[t] = o, a, d.log_prob(a).sum(-1)
                buf_val[t] = agent.critic(o).squeeze(-1)
                obs, reward, term, trunc, _ = env.step(a.numpy())
                buf_rew[t] = torch.as_tensor(reward, dtype=torch.float32)
                buf_done[t] = torch.as_tensor(term | trunc, dtype=torch.float32)
                buf_valid[t] = torch.as_tensor(~restarted, dtype=torch.float32)
                restarted = term | trunc
            next_val = agent.critic(torch.as_tensor(obs)).squeeze(-1)
            adv = torch.zeros_like(buf_rew)
            last = torch.zeros(num_envs)
            for t in reversed(range(steps)):
                nv = next_val if t == steps - 1 else buf_val[t + 1]
                nonterminal = 1.0 - buf_done[t]
                delta = buf_rew[t] + gamma * nv * nonterminal - buf_val[t]
                last = delta + gamma * lam * nonterminal * last
                adv[t] = last
            ret = adv + buf_val
        flat = lambda x: x.reshape(steps * num_envs, *x.shape[2:])  # noqa: E731
        b_obs, b_act, b_logp, b_adv, b_ret, b_val = map(flat, (buf_obs, buf_act, buf_logp, adv, ret, buf_val))
        keep = flat(buf_valid) > 0
        b_obs, b_act, b_logp, b_adv, b_ret, b_val = (x[keep] for x in (b_obs, b_act, b_logp, b_adv, b_ret, b_val))
        n = len(b_obs)
        with torch.no_grad():
            old = agent.dist(b_obs)
        for _ in range(epochs):
            order = torch.randperm(n)
            for i in range(0, n, minibatch):
                idx = order[i:i + minibatch]
                d = agent.dist(b_obs[idx])
                ratio = (d.log_prob(b_act[idx]).sum(-1) - b_logp[idx]).exp()
                a = (b_adv[idx] - b_adv[idx].mean()) / (b_adv[idx].std() + 1e-8)
                surrogate = torch.min(ratio * a, ratio.clamp(1 - clip, 1 + clip) * a).mean()
                old_d = torch.distributions.Normal(old.loc[idx], old.scale[idx])
                kl = torch.distributions.kl_divergence(old_d, d).sum(-1).mean()
                v = agent.critic(b_obs[idx]).squeeze(-1)
                v_loss = ((v - b_ret[idx]) ** 2).clamp(max=vf_clip).mean()
                loss = -surrogate + kl_coeff * kl + v_loss
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
        yield steps * num_envs
