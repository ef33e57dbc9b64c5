"""RLlib's default PPO module, with the Gaussian policy's noise bounded by the experiment.

RLlib starts the log standard deviation of every action axis near 0 (a std of about 1 in action
units, here the whole thrust range), and the delta-V penalty then spends most of training shrinking
it. `initial_log_std` (natural log of the std, action units) starts it where the experiment says.
`log_std_cap` (a buffer, so it travels with the weights to every env runner and into checkpoints)
is the largest log-std the module outputs; the training driver lowers it on a schedule
(`algorithm.max_log_std`), +inf (no cap) otherwise.
"""
from __future__ import annotations

import torch
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.columns import Columns


class PPOModule(DefaultPPOTorchRLModule):
    """DefaultPPOTorchRLModule; model_config["initial_log_std"] (float or None) sets the start noise,
    the buffer `log_std_cap` bounds it from above."""

    def setup(self):
        super().setup()
        self.register_buffer("log_std_cap", torch.tensor(float("inf")))
        initial = self.model_config.get("initial_log_std") if isinstance(self.model_config, dict) else None
        if initial is not None:
            set_initial_log_std(self.pi, float(initial))

    def _forward(self, batch, **kwargs):
        return self._capped(super()._forward(batch, **kwargs))

    def _forward_train(self, batch, **kwargs):
        return self._capped(super()._forward_train(batch, **kwargs))

    def _capped(self, output: dict) -> dict:
        """[mean, log_std] with log_std at most `log_std_cap` (the mean untouched); as it is
        without a cap, so an uncapped module pays nothing on each forward."""
        if torch.isinf(self.log_std_cap):
            return output
        inputs = output[Columns.ACTION_DIST_INPUTS]
        mean, log_std = inputs.chunk(2, dim=-1)
        output[Columns.ACTION_DIST_INPUTS] = torch.cat([mean, torch.minimum(log_std, self.log_std_cap)], dim=-1)
        return output


def set_initial_log_std(pi_head: torch.nn.Module, value: float) -> None:
    """Make a Gaussian pi head output log-std `value` for every input, at initialisation.

    A free log-std (state-independent parameter) is filled with `value`; a state-dependent one (the
    second half of the last layer's outputs) gets bias `value` and zero weights, so it starts flat.
    """
    with torch.no_grad():
        if isinstance(getattr(pi_head, "log_std", None), torch.nn.Parameter):
            pi_head.log_std.fill_(value)
            return
        last = [m for m in pi_head.modules() if isinstance(m, torch.nn.Linear)][-1]
        half = last.out_features // 2
        last.weight[half:].zero_()
        last.bias[half:].fill_(value)
