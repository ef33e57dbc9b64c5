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

RLlib's PPO loss also computes and logs, every minibatch, six statistics (policy loss, value
losses clipped and unclipped, explained variance, entropy, KL) with `window=1`: the update's
result keeps the last minibatch's alone. Here the loss is RLlib's, op for op, and only what the
loss needs is computed per minibatch; the statistics are computed once, from the last
minibatch's (detached) tensors, and logged before PPO's KL-coefficient update reads them.
Training is bit-identical to RLlib's own learner, every statistic included (tests/test_connectors.py
trains both). With `algorithm.imitation` the loss also has the teaching filter's term
(`corl_inspect.training.imitation`), logged as `imitation_loss` beside `imitation_active` (the
share of the minibatch's steps on which the filter would have changed the command).
"""
from __future__ import annotations

import logging

import torch
from ray.rllib.algorithms.ppo.ppo import LEARNER_RESULTS_KL_KEY, LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY
from ray.rllib.algorithms.ppo.ppo import LEARNER_RESULTS_VF_LOSS_UNCLIPPED_KEY as VF_UNCLIPPED_KEY
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from ray.rllib.evaluation.postprocessing import Postprocessing
from ray.rllib.utils.torch_utils import explained_variance

from corl_inspect.teacher import ACTIVE
from corl_inspect.training.imitation import WEIGHT, imitation_loss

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


def masked_mean(mask: torch.Tensor | None):
    """RLlib's `possibly_masked_mean`: the mean over the entries `mask` keeps (all without one)."""
    if mask is None:
        return torch.mean
    num_valid = torch.sum(mask)
    return lambda data: torch.sum(data[mask]) / num_valid


class PPOLearner(PPOTorchLearner):
    def build(self) -> None:
        super().build()
        self._last_loss_stats: dict = {}  # module id -> what its statistics are computed from
        self._last_imitation: dict = {}  # module id -> (imitation loss, share of taught steps), last minibatch

    def compute_loss_for_module(self, *, module_id, config, batch, fwd_out):
        """RLlib 2.61's `PPOTorchLearner.compute_loss_for_module`, op for op, less its statistics,
        which `after_gradient_based_update` computes once, from the last minibatch."""
        module = self.module[module_id].unwrapped()
        mask = batch[Columns.LOSS_MASK] if Columns.LOSS_MASK in batch else None
        mean = masked_mean(mask)
        curr_action_dist = module.get_train_action_dist_cls().from_logits(fwd_out[Columns.ACTION_DIST_INPUTS])
        prev_action_dist = module.get_exploration_action_dist_cls().from_logits(batch[Columns.ACTION_DIST_INPUTS])
        logp_ratio = torch.exp(curr_action_dist.logp(batch[Columns.ACTIONS]) - batch[Columns.ACTION_LOGP])
        if config.use_kl_loss:
            mean_kl_loss = mean(prev_action_dist.kl(curr_action_dist))
        else:
            mean_kl_loss = torch.tensor(0.0, device=logp_ratio.device)
        curr_entropy = curr_action_dist.entropy()
        advantages = batch[Postprocessing.ADVANTAGES]
        surrogate_loss = torch.min(advantages * logp_ratio,
                                   advantages * torch.clamp(logp_ratio, 1 - config.clip_param, 1 + config.clip_param))
        if config.use_critic:
            value_fn_out = module.compute_values(batch, embeddings=fwd_out.get(Columns.EMBEDDINGS))
            vf_loss = torch.pow(value_fn_out - batch[Postprocessing.VALUE_TARGETS], 2.0)
            vf_loss_clipped = torch.clamp(vf_loss, 0, config.vf_clip_param)
        else:
            value_fn_out = vf_loss = vf_loss_clipped = torch.tensor(0.0, device=surrogate_loss.device)
        total_loss = mean(-surrogate_loss + config.vf_loss_coeff * vf_loss_clipped
                          - self.entropy_coeff_schedulers_per_module[module_id].get_current_value() * curr_entropy)
        if config.use_kl_loss:
            total_loss += self.curr_kl_coeffs_per_module[module_id] * mean_kl_loss
        if ACTIVE in batch:  # a filter teaches (algorithm.imitation)
            taught, share = imitation_loss(fwd_out[Columns.ACTION_DIST_INPUTS], batch,
                                           config.learner_config_dict[WEIGHT], mean)
            total_loss = total_loss + taught
            self._last_imitation[module_id] = (taught.detach(), share)
        self._last_loss_stats[module_id] = (
            mask, config.use_critic, surrogate_loss.detach(), vf_loss.detach(), vf_loss_clipped.detach(),
            batch[Postprocessing.VALUE_TARGETS], value_fn_out.detach(), curr_entropy.detach(), mean_kl_loss.detach())
        return total_loss

    def after_gradient_based_update(self, *, timesteps) -> None:
        """The last minibatch's loss statistics, as RLlib's loss logs them (window 1), then PPO's
        own after-update work (its KL-coefficient update reads the KL logged here)."""
        for module_id, (mask, use_critic, surrogate, vf, vf_clipped, targets, values, entropy, kl) in (
                self._last_loss_stats.items()):
            mean = masked_mean(mask)
            self.metrics.log_dict({
                POLICY_LOSS_KEY: -mean(surrogate),
                VF_LOSS_KEY: mean(vf_clipped) if use_critic else vf_clipped,
                VF_UNCLIPPED_KEY: mean(vf) if use_critic else vf,
                LEARNER_RESULTS_VF_EXPLAINED_VAR_KEY: explained_variance(targets, values),
                ENTROPY_KEY: mean(entropy),
                LEARNER_RESULTS_KL_KEY: kl,
            }, key=module_id, window=1)
        for module_id, (taught, share) in self._last_imitation.items():
            self.metrics.log_dict({"imitation_loss": taught, "imitation_active": share}, key=module_id, window=1)
        self._last_loss_stats.clear()
        self._last_imitation.clear()
        super().after_gradient_based_update(timesteps=timesteps)

    def apply_gradients(self, gradients_dict) -> None:
        super().apply_gradients(finite_gradients(gradients_dict))

    def _compute_off_policyness(self, batch) -> None:
        """Not computed: a statistic for asynchronous sampling, read by nothing here (docstring above)."""
