"""A safety filter as the policy's teacher (`algorithm.imitation`): the learner's batch columns
and the loss term.

The env reports, in each step's info, the action of the command the filter would allow
(`imitation_target`) and whether it differs from the policy's (`imitation_active`;
`corl_inspect.teacher`, per action column). `ImitationColumns`, a learner connector piece, copies
both into the train batch beside each action (the info returned by the step that action took);
`imitation_loss` is `weight` x the mean over the batch's valid steps of the squared gap between
mean action and target, summed over the active columns.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2

from corl_inspect.teacher import ACTIVE, TARGET

WEIGHT = "imitation_weight"  # key in the PPOConfig's learner_config_dict


class ImitationColumns(ConnectorV2):
    """Columns `imitation_target` (B, A) float32 and `imitation_active` (B, A) bool of the train
    batch, one row per action (and one inactive row for PPO's artificial bootstrap step)."""

    def __call__(self, *, rl_module, batch, episodes, explore=None, shared_data=None, **kwargs) -> Any:
        if not (shared_data or {}).get("_added_loss_mask_for_valid_episode_ts"):
            raise RuntimeError("ImitationColumns runs after PPO's AddOneTsToEpisodesAndTruncate (a PPO learner "
                               "with its default connectors)")
        for episode in self.single_agent_episode_iterator(episodes, agents_that_stepped_only=False):
            n = len(episode)  # PPO's learner has added one artificial step (its loss mask drops it)
            infos = episode.get_infos(slice(1, n + 1))  # the info each action's step returned
            target = np.stack([info[TARGET] for info in infos]).astype(np.float32)
            active = np.stack([info[ACTIVE] for info in infos]).astype(bool)
            active[-1] = False  # the artificial step repeats the last info
            self.add_n_batch_items(batch, TARGET, list(target), n, episode)
            self.add_n_batch_items(batch, ACTIVE, list(active), n, episode)
        return batch


def imitation_loss(action_dist_inputs: torch.Tensor, batch, weight: float, mean) -> tuple[torch.Tensor, torch.Tensor]:
    """(`weight` x the mean of the squared gap mu - target summed over the active columns, the
    share of steps with an active column), both means taken by `mean` (the loss mask's).
    `action_dist_inputs` (B, 2A): a diagonal Gaussian's mean and log-std, as RLlib's
    TorchDiagGaussian reads them."""
    mu = action_dist_inputs[..., :action_dist_inputs.shape[-1] // 2]
    active = batch[ACTIVE].to(mu.dtype)
    squared = (active * (mu - batch[TARGET]) ** 2).sum(dim=-1)
    return weight * mean(squared), mean(active.amax(dim=-1)).detach()
