"""Lean connector pipelines for sampling: one piece each way instead of RLlib's default six and seven.

For a single-agent, stateless module on a vector env RLlib's default pipelines reduce to this:
stack the copies' latest observations into one float32 tensor (env to module), and sample the
actions from the module's distribution, take their log-probabilities and hand every column back
as numpy arrays indexed by copy (module to env). The defaults get there item by item (a batch of
per-episode lists, then unbatched and listified again), which costs about a sixth of a tuned
training iteration (docs/performance.md). These two pieces do the same arithmetic in the same
order, so the sampled actions, and with them the whole training, are bit-identical
(tests/test_connectors.py). `algorithm.connectors: rllib` restores RLlib's defaults.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.utils.numpy import convert_to_numpy


class ObservationsToTensor(ConnectorV2):
    """The copies' latest observations, (E, obs) float32 tensor, as the module's batch."""

    def __call__(self, *, rl_module, batch, episodes, explore=None, shared_data=None, **kwargs) -> Any:
        observations = kwargs.get(Columns.OBS)  # the env runner passes them along, one row per copy
        if observations is None:
            observations = [episode.get_observations(-1) for episode in episodes]
        tensor = torch.from_numpy(np.stack(observations))
        return {Columns.OBS: tensor.float() if tensor.is_floating_point() else tensor}


class SampleActions(ConnectorV2):
    """Actions drawn from the module's distribution (its mode when not exploring) and their
    log-probabilities, beside the module's other outputs, as numpy arrays (E, ...)."""

    def __call__(self, *, rl_module, batch, episodes, explore=None, shared_data=None, **kwargs) -> Any:
        if Columns.ACTIONS not in batch:  # as RLlib's GetActions
            cls = rl_module.get_exploration_action_dist_cls() if explore else rl_module.get_inference_action_dist_cls()
            distribution = cls.from_logits(batch[Columns.ACTION_DIST_INPUTS])
            if not explore:
                distribution = distribution.to_deterministic()
            batch[Columns.ACTIONS] = distribution.sample()
            if Columns.ACTION_LOGP not in batch:
                batch[Columns.ACTION_LOGP] = distribution.logp(batch[Columns.ACTIONS])
        return convert_to_numpy(batch)


def lean_env_runner_options() -> dict[str, Any]:
    """`PPOConfig.env_runners` keywords that replace both default sampling pipelines."""
    return {
        "env_to_module_connector": lambda env=None, spaces=None, device=None: ObservationsToTensor(),
        "module_to_env_connector": lambda env=None, spaces=None: SampleActions(),
        "add_default_connectors_to_env_to_module_pipeline": False,
        "add_default_connectors_to_module_to_env_pipeline": False,
    }
