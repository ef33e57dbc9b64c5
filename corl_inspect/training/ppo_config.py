"""An experiment's `algorithm:` section as an RLlib `PPOConfig` (new API stack)."""
from __future__ import annotations

import dataclasses

import gymnasium as gym
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

from corl_inspect.assembly import assemble
from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment
from corl_inspect.training import rllib_env
from corl_inspect.training.callbacks import EpisodeMetrics
from corl_inspect.training.connectors import lean_env_runner_options
from corl_inspect.training.env_runner import EnvRunner
from corl_inspect.training.imitation import WEIGHT, ImitationColumns
from corl_inspect.training.learner import PPOLearner
from corl_inspect.training.curriculum_callback import CurriculumCallback
from corl_inspect.training.ppo_module import PPOModule


def env_config(experiment: Experiment, parameters: dict[str, float] | None = None) -> dict:
    """What every env runner needs to build the env, in plain data."""
    config = {
        "experiment": experiment.to_plain(),
        "info": "episode",  # RLlib reads only outcomes and finished episodes from info
        "parameters": dict(parameters or {}),
    }
    if experiment.teacher is not None:
        config["teacher"] = experiment.teacher  # its target in every step's info
    return config


def ppo_config(experiment: Experiment, seed: int = 0) -> PPOConfig:
    """The PPO configuration of the experiment, checked by RLlib (bad pass-through keys included)."""
    if experiment.algorithm is None:
        raise ExperimentError("the experiment has no algorithm: section", key="algorithm")
    a = experiment.algorithm
    config = (
        PPOConfig()
        # the env clips actions to its bounds itself; RLlib's per-item unsquash (identity for
        # [-1, 1] bounds) costs a fifth of the sampling time, so it is switched off
        .environment(rllib_env.register(), env_config=env_config(experiment), normalize_actions=False,
                     clip_actions=False)
        .env_runners(
            num_env_runners=a.num_env_runners,
            num_envs_per_env_runner=a.num_envs_per_env_runner,
            gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT,
            env_runner_cls=EnvRunner if a.env_runner == "lean" else SingleAgentEnvRunner,
            **(lean_env_runner_options() if a.connectors == "lean" else {}),
        )
        .training(
            lr=a.lr, gamma=a.gamma, lambda_=a.lambda_, clip_param=a.clip_param, vf_clip_param=a.vf_clip_param,
            kl_coeff=a.kl_coeff, kl_target=a.kl_target, entropy_coeff=a.entropy_coeff,
            train_batch_size_per_learner=a.train_batch_size, minibatch_size=a.minibatch_size, num_epochs=a.num_epochs,
        )
        .learners(learner_class=PPOLearner)
        .learners(**_imitation_options(experiment))
        .rl_module(rl_module_spec=RLModuleSpec(module_class=PPOModule, model_config=dataclasses.asdict(DefaultModelConfig(
            fcnet_hiddens=list(a.hidden), fcnet_activation=a.activation, vf_share_layers=not a.separate_critic,
            free_log_std=a.free_log_std)) | {"initial_log_std": a.initial_log_std}))
        .callbacks([EpisodeMetrics, CurriculumCallback])
        # RLlib's two NaN checks per gradient tensor and minibatch are off; PPOLearner makes one fused
        # check with RLlib's rule (a non-finite gradient becomes nan_to_num of itself)
        .framework(torch_skip_nan_gradients=True)
        .debugging(seed=seed, log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=1)
    )
    for method, kwargs in a.rllib.items():
        if not hasattr(config, method) or method.startswith("_"):
            raise ExperimentError("not a PPOConfig method", key=f"algorithm.rllib.{method}", given=method)
        try:
            getattr(config, method)(**kwargs)
        except (TypeError, ValueError) as exc:
            raise ExperimentError(f"RLlib refused it: {exc}", key=f"algorithm.rllib.{method}", given=kwargs) from None
    if a.connectors == "lean":
        _check_lean(config)
    return config


def _imitation_options(experiment: Experiment) -> dict:
    """`PPOConfig.learners` keywords for `algorithm.imitation`: the learner connector piece that
    puts the teacher's target into the batch, and the term's weight (none without it). The
    teacher is checked here, on one copy of the env, before anything starts."""
    a = experiment.algorithm
    if a.imitation is None:
        return {}
    assemble(experiment, 1, info_level="episode", teacher=a.imitation.filter)
    return {"learner_connector": lambda observation_space=None, action_space=None: ImitationColumns(),
            "learner_config_dict": {WEIGHT: a.imitation.weight}}


def _check_lean(config: PPOConfig) -> None:
    """The lean connectors do what RLlib's default pipelines do for a stateless module whose actions
    go to the env as they are; a pass-through setting that needs more is refused, not ignored."""
    model = config.rl_module_spec.model_config if isinstance(config.rl_module_spec.model_config, dict) else {}
    needs = [name for name, on in (("normalize_actions", config.normalize_actions), ("clip_actions", config.clip_actions),
                                   ("use_lstm", model.get("use_lstm")), ("use_attention", model.get("use_attention")))
             if on]
    if needs:
        raise ExperimentError(f"the lean sampling connectors do not {', '.join(needs)}", key="algorithm.connectors",
                              given="lean", allowed="rllib (RLlib's default pipelines), or leave those settings off")
