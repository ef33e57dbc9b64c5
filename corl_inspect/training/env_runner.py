"""RLlib's single-agent env runner, without the per-step episode callbacks that nobody listens to.

Each sampling step RLlib calls `on_episode_step` once per env copy on every callback object (a
keyword dict built and a dispatch per copy and callback, about 3 % of a tuned iteration), also
where every callback inherits RLlib's empty `on_episode_step`. This runner makes that call only
where a callback of the config overrides the method or a function is configured for it; every
other callback (episode start and end, sampling, ...) runs as in RLlib.
"""
from __future__ import annotations

from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner


def observes_steps(callbacks, functions) -> bool:
    """Whether any of the callback objects overrides `on_episode_step`, or any function is set for it."""
    return bool(functions) or any(type(c).on_episode_step is not RLlibCallback.on_episode_step for c in callbacks)


class EnvRunner(SingleAgentEnvRunner):
    def _make_on_episode_callback(self, which, idx, episodes):
        if which == "on_episode_step":
            if not hasattr(self, "_observes_steps"):
                self._observes_steps = observes_steps(self._callbacks, self.config.callbacks_on_episode_step)
            if not self._observes_steps:
                return
        super()._make_on_episode_callback(which, idx, episodes)
