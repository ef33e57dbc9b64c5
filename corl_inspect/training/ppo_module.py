"""RLlib's default PPO module, with the Gaussian policy's noise bounded by the experiment.

RLlib starts the log standard deviation of every action axis near 0 (a std of about 1 in action
units, here the whole thrust range), and the delta-V penalty then spends most of training shrinking
it. `initial_log_std` (natural log of the std, action units) starts it where the experiment says.
`log_std_cap` (a buffer, so it travels with the weights to every env runner and into checkpoints)
is the largest log-std the module outputs; the training driver lowers it on a schedule
(`algorithm.max_log_std`), +inf (no cap) otherwise.

RLlib switches a torch module to eval mode around every sampling forward pass and back to train
mode before every minibatch, each switch a walk over all submodules (about 4 % of a tuned
iteration). No layer of RLlib's MLP encoders and heads behaves differently in the two modes; when
the module is built it is checked for dropout and batch-norm modules, and only without them are
the switches skipped.
"""
from __future__ import annotations

import torch
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModule

MODE_DEPENDENT = (torch.nn.modules.dropout._DropoutNd, torch.nn.modules.batchnorm._NormBase)


class PPOModule(DefaultPPOTorchRLModule):
    """DefaultPPOTorchRLModule; model_config["initial_log_std"] (float or None) sets the start noise,
    the buffer `log_std_cap` bounds it from above."""

    def setup(self):
        super().setup()
        self.register_buffer("log_std_cap", torch.tensor(float("inf")))
        initial = self.model_config.get("initial_log_std") if isinstance(self.model_config, dict) else None
        if initial is not None:
            set_initial_log_std(self.pi, float(initial))
        self._mode_free = mode_free(self)

    def forward_exploration(self, batch, **kwargs):
        if self._mode_free:
            return self._forward_exploration(batch, **kwargs)
        return super().forward_exploration(batch, **kwargs)

    def forward_inference(self, batch, **kwargs):
        if self._mode_free:
            return self._forward_inference(batch, **kwargs)
        return super().forward_inference(batch, **kwargs)

    def forward_train(self, batch, **kwargs):
        if self._mode_free:  # RLModule's, without TorchRLModule's switch to train mode
            return RLModule.forward_train(self, batch, **kwargs)
        return super().forward_train(batch, **kwargs)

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


def mode_free(module: torch.nn.Module) -> bool:
    """No layer of `module` behaves differently in train and eval mode (no dropout, no batch norm)."""
    return not any(isinstance(m, MODE_DEPENDENT) for m in module.modules())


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
