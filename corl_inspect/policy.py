"""A trained RLlib module as a plain numpy policy: observations (E, d) -> actions (E, k).

Shared by training (the in-training evaluation runs the live module) and evaluation (which
loads a checkpoint's module without Ray).
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch
from ray.rllib.core.columns import Columns

from corl_inspect.saved_state import MODULE_PATH


def deterministic_policy(module):
    """The module's deterministic action (the Gaussian's mean) for a batch of observations.

    For RLlib's PPO module with a separate critic and a diagonal Gaussian, the mean is the first
    half of the pi head's output on the actor encoder's features: that path alone is run (the
    same layers, so the same numbers to the last bit as `forward_inference`, which also runs the
    critic's encoder and RLlib's batch handling: about 2.3x slower for 100 observations).
    Other modules go through `forward_inference` and the action distribution.
    """
    dist_cls = module.get_inference_action_dist_cls()
    actor = getattr(getattr(module, "encoder", None), "actor_encoder", None)
    if actor is not None and dist_cls.__name__ == "TorchDiagGaussian" and getattr(module, "pi", None) is not None:
        from ray.rllib.core.models.base import ENCODER_OUT

        size = module.action_space.shape[0]

        def act(obs: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                features = actor({Columns.OBS: torch.as_tensor(np.asarray(obs), dtype=torch.float32)})[ENCODER_OUT]
                return module.pi(features)[:, :size].numpy()  # [mean, log_std]: the cap touches only log_std

        return act

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(obs), dtype=torch.float32)})
            return dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic().sample().numpy()

    return act


ACTIONS = ("mean", "sampled")  # how a policy acts: its Gaussian's mean (the default), or drawn from it


def checked_actions(actions: str) -> str:
    """`actions` if it is one of ACTIONS, else a ValueError naming them."""
    if actions not in ACTIONS:
        raise ValueError(f"actions must be one of {', '.join(ACTIONS)}, got {actions!r}")
    return actions


def sampled_policy(module, seed: int):
    """Actions drawn from the module's diagonal Gaussian (the noise it trained with, a log-std
    cap included), from a torch generator seeded with `seed`: reproducible, and apart from
    torch's global random state. A module with another action distribution is refused."""
    name = module.get_exploration_action_dist_cls().__name__
    if name != "TorchDiagGaussian":
        raise ValueError(f"sampled actions need a diagonal Gaussian policy; this module's actions are {name}")
    generator = torch.Generator().manual_seed(seed)

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = module.forward_exploration({Columns.OBS: torch.as_tensor(np.asarray(obs), dtype=torch.float32)})
            mean, log_std = out[Columns.ACTION_DIST_INPUTS].chunk(2, dim=-1)
            return (mean + torch.exp(log_std) * torch.randn(mean.shape, generator=generator)).numpy()

    return act


def load_module(checkpoint: Path):
    """The policy module of an RLlib checkpoint folder (no Ray needed)."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    for name in ("ray.rllib", "ray._common.deprecation"):  # a deprecation notice on every load
        logging.getLogger(name).setLevel(logging.ERROR)
    return RLModule.from_checkpoint(str((Path(checkpoint) / MODULE_PATH).resolve()))  # RLlib wants an absolute path


def load_policy(checkpoint: Path, actions: str = "mean", seed: int = 0):
    """The checkpoint's policy as a numpy function: deterministic (`actions="mean"`), or drawing
    its actions from its Gaussian with the generator seed `seed` (`"sampled"`)."""
    checked_actions(actions)
    torch.set_num_threads(1)
    module = load_module(checkpoint)
    return sampled_policy(module, seed) if actions == "sampled" else deterministic_policy(module)
