"""RLlib's single-agent env runner with its per-copy sampling bookkeeping made lean.

`EnvRunner._sample` is RLlib 2.61's `SingleAgentEnvRunner._sample` (Apache 2.0) with the same
episodes, callbacks and metrics, and three costs removed (docs/performance.md):

- the observations and actions of the copies are split into rows with `list()` where they are
  one array (a Box space), instead of RLlib's `unbatch`, which walks them as nested structures
  (about 6 us a copy, a third of the bookkeeping of a tuned iteration); other spaces keep `unbatch`;
- the module's outputs are split into rows once per key and step, not looked up key by key for
  every copy;
- `on_episode_step` is called only where a callback of the config overrides it or a function is
  configured for it (RLlib calls it per copy per step on every callback, also where all inherit
  RLlib's empty method: 3 % of a tuned iteration).

The rows are the same numpy views and scalars `unbatch` and `v[i]` give, so training is bit-identical
(weights and every logged number; tests/test_connectors.py trains with this runner and with
RLlib's own, `algorithm.env_runner: rllib`). The `_sample` body is pinned to ray 2.61 (pyproject.toml):
a newer RLlib must be compared again.
"""
from __future__ import annotations

from typing import List, Optional

import numpy as np
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.columns import Columns
from ray.rllib.env.env_runner import ENV_STEP_FAILURE
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.utils.metrics import (ENV_TO_MODULE_CONNECTOR, MODULE_TO_ENV_CONNECTOR, RLMODULE_INFERENCE_TIMER,
                                     WEIGHTS_SEQ_NO)
from ray.rllib.utils.spaces.space_utils import unbatch


def observes_steps(callbacks, functions) -> bool:
    """Whether any of the callback objects overrides `on_episode_step`, or any function is set for it."""
    return bool(functions) or any(type(c).on_episode_step is not RLlibCallback.on_episode_step for c in callbacks)


def rows(batch) -> list:
    """The copies' rows of a batch: `list()` of one array (the same views `unbatch` gives), else `unbatch`."""
    return list(batch) if isinstance(batch, np.ndarray) else unbatch(batch)


class EnvRunner(SingleAgentEnvRunner):
    def _observes_steps(self) -> bool:
        if not hasattr(self, "_observes_steps_cached"):
            self._observes_steps_cached = observes_steps(self._callbacks, self.config.callbacks_on_episode_step)
        return self._observes_steps_cached

    def _sample(self, *, num_timesteps: Optional[int] = None, num_episodes: Optional[int] = None, explore: bool,
                random_actions: bool = False, force_reset: bool = False) -> List[SingleAgentEpisode]:
        ts = 0
        eps = 0
        done_episodes_to_return: List[SingleAgentEpisode] = []
        if force_reset or num_episodes is not None or self._needs_initial_reset:
            ts = 0
            self._reset_envs_and_episodes(explore)
        if num_episodes is not None:
            self._needs_initial_reset = True
        step_callbacks = self._observes_steps()  # changed: known once
        while (ts < num_timesteps) if num_timesteps is not None else (eps < num_episodes):
            if random_actions:
                to_env = {Columns.ACTIONS: self.env.action_space.sample()}
            else:
                to_module = self._cached_to_module
                assert to_module is not None
                self._cached_to_module = None
                if explore:
                    global_env_steps_lifetime = (
                        self.num_env_steps_sampled_lifetime // (self.config.num_env_runners or 1) + ts
                    ) * (self.config.num_env_runners or 1)
                    with self.metrics.log_time(RLMODULE_INFERENCE_TIMER):
                        to_env = self.module.forward_exploration(to_module, t=global_env_steps_lifetime)
                else:
                    with self.metrics.log_time(RLMODULE_INFERENCE_TIMER):
                        to_env = self.module.forward_inference(to_module)
                to_env = self._module_to_env(rl_module=self.module, batch=to_env, episodes=self._ongoing_episodes,
                                             explore=explore, shared_data=self._shared_data, metrics=self.metrics,
                                             metrics_prefix_key=(MODULE_TO_ENV_CONNECTOR,))
            actions = to_env.pop(Columns.ACTIONS)
            actions_for_env = to_env.pop(Columns.ACTIONS_FOR_ENV, actions)
            results = self._try_env_step(actions_for_env)
            if results == ENV_STEP_FAILURE:
                ts = 0
                self._reset_envs_and_episodes(explore)
                continue
            observations, rewards, terminateds, truncateds, infos = results
            observations, actions = rows(observations), rows(actions)  # changed: list() for one array
            outputs = {k: list(v) if isinstance(v, np.ndarray) else v for k, v in to_env.items()}  # changed: once
            call_on_episode_start = set()
            episodes = self._ongoing_episodes
            for env_index in range(self.num_envs):
                extra_model_output = {k: v[env_index] for k, v in outputs.items()}
                extra_model_output[WEIGHTS_SEQ_NO] = self._weights_seq_no
                episode = episodes[env_index]
                if not episode.is_reset:
                    episode.add_env_reset(observation=observations[env_index], infos=infos[env_index])
                    call_on_episode_start.add(env_index)
                else:
                    ts += 1
                    episode.add_env_step(observation=observations[env_index], action=actions[env_index],
                                         reward=rewards[env_index], infos=infos[env_index],
                                         terminated=terminateds[env_index], truncated=truncateds[env_index],
                                         extra_model_outputs=extra_model_output)
            if self.module is not None:
                kwargs = {Columns.OBS: observations, Columns.ACTIONS: actions, Columns.REWARDS: rewards,
                          Columns.INFOS: infos, Columns.TERMINATEDS: terminateds, Columns.TRUNCATEDS: truncateds}
                self._cached_to_module = self._env_to_module(
                    episodes=self._ongoing_episodes, batch={}, explore=explore, rl_module=self.module,
                    shared_data=self._shared_data, metrics=self.metrics, metrics_prefix_key=(ENV_TO_MODULE_CONNECTOR,),
                    **kwargs)
            for env_index in range(self.num_envs):
                if env_index in call_on_episode_start:
                    self._make_on_episode_callback("on_episode_start", env_index, self._ongoing_episodes)
                elif step_callbacks:  # changed: no call where nobody listens
                    self._make_on_episode_callback("on_episode_step", env_index, self._ongoing_episodes)
                if self._ongoing_episodes[env_index].is_done:
                    eps += 1
                    self._make_on_episode_callback("on_episode_end", env_index, self._ongoing_episodes)
                    if self.episodes_to_numpy:
                        done_episodes_to_return.append(self._ongoing_episodes[env_index].to_numpy())
                    else:
                        done_episodes_to_return.append(self._ongoing_episodes[env_index])
                    self._new_episode(env_index, self._ongoing_episodes)
                    if num_episodes is not None and eps >= num_episodes:
                        break
        self._done_episodes_for_metrics.extend(done_episodes_to_return)
        ongoing_episodes_to_return = []
        if num_timesteps is not None:
            ongoing_episodes_continuations = [
                e.cut(len_lookback_buffer=self.config.episode_lookback_horizon) for e in self._ongoing_episodes]
            for e in self._ongoing_episodes:
                if e.t == 0:
                    continue
                e.validate()
                self._ongoing_episodes_for_metrics[e.id_].append(e)
                ongoing_episodes_to_return.append(e.to_numpy() if self.episodes_to_numpy else e)
            self._ongoing_episodes = ongoing_episodes_continuations
        self._log_env_steps(metric=self._metrics_num_env_steps_sampled, num_steps=ts)
        self._increase_sampled_metrics(ts, len(done_episodes_to_return))
        return done_episodes_to_return + ongoing_episodes_to_return
