"""A trained RLlib module as a plain numpy policy: observations (E, d) -> actions (E, k)."""
from __future__ import annotations

import numpy as np
import torch
from ray.rllib.core.columns import Columns


def deterministic_policy(module):
    """The module's deterministic action (the Gaussian's mean) for a batch of observations."""
    dist_cls = module.get_inference_action_dist_cls()

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(obs), dtype=torch.float32)})
            return dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic().sample().numpy()

    return act
