"""RLlib's PPO learner, with its NaN handling of gradients done in one fused check and without
its off-policyness statistic.

RLlib (2.61, `torch_skip_nan_gradients=False`) tests every gradient tensor for NaN and inf twice
per minibatch (about 4 % of a tuned iteration), sets a non-finite one to `nan_to_num` of itself
with a warning, and steps the optimiser. This learner runs with RLlib's checks off
(`torch_skip_nan_gradients=True`, set in `ppo_config`) and makes one check instead, the norms of
all gradients at once: where all are finite the gradients go to the optimiser as they are (what
RLlib does then), and otherwise each non-finite one becomes `nan_to_num` of itself, as in RLlib.

Before every minibatch RLlib also logs how many weight updates lie between the sampling policy
and the learner (`diff_num_grad_updates_vs_sampler_policy`, a diagnostic for asynchronous
algorithms; two tensor reductions and a metrics entry, about 2 % of a tuned update). Here the
sampler's weights are always one update behind and nothing reads it: this learner skips it.
Training is bit-identical to RLlib's own learner (tests/test_connectors.py trains both).
"""
from __future__ import annotations

import logging

import torch
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner

logger = logging.getLogger(__name__)


def finite_gradients(gradients: dict) -> dict:
    """The gradients, each non-finite one replaced by `nan_to_num` of itself (RLlib's rule)."""
    tensors = [g for g in gradients.values() if g is not None]
    if not tensors or bool(torch.stack(torch._foreach_norm(tensors)).isfinite().all()):
        return gradients  # a norm is finite only if every entry is (a huge finite one passes the slow path)
    out = {}
    for pid, grad in gradients.items():
        if grad is not None and not torch.isfinite(grad).all():
            logger.warning(f"Gradients {pid} contain `nan/inf` values; replaced by nan_to_num (NaN -> 0, inf -> the "
                           "largest float), as RLlib does")
            grad = torch.nan_to_num(grad)
        out[pid] = grad
    return out


class PPOLearner(PPOTorchLearner):
    def apply_gradients(self, gradients_dict) -> None:
        super().apply_gradients(finite_gradients(gradients_dict))

    def _compute_off_policyness(self, batch) -> None:
        """Not computed: a statistic for asynchronous sampling, read by nothing here (docstring above)."""
