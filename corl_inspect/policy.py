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

from corl_inspect.run_folder import MODULE_PATH


def deterministic_policy(module):
    """The module's deterministic action (the Gaussian's mean) for a batch of observations."""
    dist_cls = module.get_inference_action_dist_cls()

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(obs), dtype=torch.float32)})
            return dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic().sample().numpy()

    return act


def load_module(checkpoint: Path):
    """The policy module of an RLlib checkpoint folder (no Ray needed)."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    for name in ("ray.rllib", "ray._common.deprecation"):  # a deprecation notice on every load
        logging.getLogger(name).setLevel(logging.ERROR)
    return RLModule.from_checkpoint(str((Path(checkpoint) / MODULE_PATH).resolve()))  # RLlib wants an absolute path


def load_policy(checkpoint: Path):
    """The checkpoint's deterministic policy, as a numpy function."""
    torch.set_num_threads(1)
    return deterministic_policy(load_module(checkpoint))
