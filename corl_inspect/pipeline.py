"""One batched step of an assembled environment, as a short pipeline over plugins.

    actions -> actuators -> simulator.step -> [simulator.reset where a copy restarts]
            -> sensors -> dones -> rewards -> glues (observation) and info

Autoreset is gymnasium's NEXT_STEP mode: the step after a copy's episode ended resets that copy
(its action is ignored, its reward is 0, it is neither terminated nor truncated), so `reset` and
the restart of a copy run through the same code.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from pydantic import ValidationError

from corl_inspect.episodes import EpisodeAccumulator
from corl_inspect.errors import ExperimentError
from corl_inspect.plugin import Plugin, Signals, Simulator
from corl_inspect.spaces import concat_boxes


@dataclass
class Named:
    key: str
    plugin: Any


class Pipeline:
    """The environment's plugins in running order, with the per-copy episode bookkeeping."""

    def __init__(
        self,
        num_envs: int,
        simulator: Simulator,
        actuators: list[Named],
        sensors: list[Named],
        glues: list[Named],
        dones: list[Named],
        rewards: list[Named],
        info: dict[str, tuple[str, str]],
        metrics: dict[str, tuple[str, str]],
        signal_spaces: dict[str, dict[str, spaces.Box]],
    ) -> None:
        self.num_envs = num_envs
        self.simulator, self.actuators, self.sensors = simulator, actuators, sensors
        self.glues, self.dones, self.rewards, self.info_sources = glues, dones, rewards, info
        self.signal_spaces = signal_spaces
        self.action_space = concat_boxes([a.plugin.action_space() for a in actuators])
        self.observation_space = concat_boxes([g.plugin.space(signal_spaces) for g in glues])
        widths = [int(np.prod(a.plugin.action_space().shape)) for a in actuators]
        self._action_splits = np.cumsum(widths)[:-1]
        self._outcome_names = np.array(["", *(d.key for d in dones)])
        self._truncating = np.array([d.plugin.truncates for d in dones], dtype=bool)
        self._all = np.ones(num_envs, dtype=bool)
        self.steps = np.zeros(num_envs, dtype=np.int64)
        self.needs_reset = np.ones(num_envs, dtype=bool)
        self.episodes = EpisodeAccumulator(num_envs, metrics)
        self.info_level = "full"  # or "episode": outcome, episode_step and finished episodes only
        self.last_signals: Signals = {}

    # --- the two entry points ---------------------------------------------------------------
    def reset(self, rng: np.random.Generator, options: dict[str, Any] | None = None):
        """Start a new episode in every copy. Returns (obs, info)."""
        started = self._all
        controls = self._act(np.zeros((self.num_envs, self.action_space.shape[0])))
        self.simulator.reset(started, rng, options)
        self.steps[:] = 0
        obs, _, _, _, info = self._observe(started, controls)
        return obs, info

    def step(self, actions: np.ndarray, rng: np.random.Generator):
        """Advance every copy one step; copies whose episode ended last step restart instead."""
        actions = self._checked(actions)
        started = self.needs_reset
        if started.any():
            actions = np.where(started[:, None], 0.0, actions)
        controls = self._act(actions)
        self.simulator.step({k: v for signal in controls.values() for k, v in signal.items()})
        self.steps += 1
        if started.any():
            self.simulator.reset(started, rng, None)
            self.steps[started] = 0
        return self._observe(started, controls)

    # --- the stages ---------------------------------------------------------------------------
    def _checked(self, actions: np.ndarray) -> np.ndarray:
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        if actions.shape[1] != self.action_space.shape[0]:
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.action_space.shape[0]}), got {actions.shape}")
        if not np.isfinite(actions).all():
            bad = np.flatnonzero(~np.isfinite(actions).all(axis=1))
            raise ValueError(
                f"action contains NaN or inf in copies {bad[:8].tolist()} (first: {actions[bad[0]].tolist()}); "
                f"actions must be finite numbers, nominally in [{self.action_space.low[0]}, {self.action_space.high[0]}]"
            )
        return actions

    def _act(self, actions: np.ndarray) -> Signals:
        slices = np.split(actions, self._action_splits, axis=1) if len(self.actuators) > 1 else [actions]
        return {a.key: a.plugin.act(s) for a, s in zip(self.actuators, slices)}

    def _observe(self, started: np.ndarray, signals: Signals):
        signals["sim"] = self.simulator.state
        signals["episode"] = {"step": self.steps}
        for sensor in self.sensors:
            signals[sensor.key] = sensor.plugin.measure(signals, started)
        running = ~started
        flags = {d.key: d.plugin.check(signals) & running for d in self.dones}
        signals["dones"] = flags
        self.last_signals = signals  # for recorders (figures, animations); not copied
        terms = {r.key: np.where(running, r.plugin.compute(signals, flags), 0.0) for r in self.rewards}
        reward = np.asarray(sum(terms.values()) if terms else np.zeros(self.num_envs), dtype=np.float64)
        code = np.zeros(self.num_envs, dtype=np.int64)
        for i in range(len(self.dones) - 1, -1, -1):  # the first done listed names the outcome
            code[flags[self.dones[i].key]] = i + 1
        ended = code > 0
        truncated = ended & np.concatenate([[False], self._truncating])[code]
        terminated = ended & ~truncated
        self.needs_reset = ended
        obs = np.concatenate([g.plugin.observe(signals) for g in self.glues], axis=1).astype(np.float32)
        if not np.isfinite(obs).all():
            self._refuse_non_finite(obs)
        raw = {name: signals[source][field] for name, (source, field) in self.info_sources.items()}
        info = self._info(raw, terms, self._outcome_names[code])
        episode = self.episodes.add(started, reward, raw)
        info["episode"] = {**episode, **{"_" + k: ended for k in episode}}
        info["_episode"] = ended
        return obs, reward, terminated, truncated, info

    def _refuse_non_finite(self, obs: np.ndarray) -> None:
        widths = [g.plugin.space(self.signal_spaces).shape[0] for g in self.glues]
        bad_columns = np.flatnonzero(~np.isfinite(obs).all(axis=0))
        edges = np.cumsum(widths)
        glue = self.glues[int(np.searchsorted(edges, bad_columns[0], side="right"))].key
        copies = np.flatnonzero(~np.isfinite(obs).all(axis=1))
        raise FloatingPointError(f"observation slice {glue!r} is NaN or inf in copies {copies[:8].tolist()}: "
                                 f"a plugin computed a non-finite value")

    def _info(self, raw: dict[str, np.ndarray], terms: dict[str, np.ndarray], outcome: np.ndarray) -> dict[str, Any]:
        """Raw quantities in gymnasium's vector layout: each key beside a `_key` mask. On the
        step an episode ends, `episode` (masked to the copies that ended) holds its return,
        length and the experiment's metrics."""
        mask = self._all
        info: dict[str, Any] = {}
        if self.info_level == "full":
            for name, value in raw.items():
                info[name], info["_" + name] = value, mask
            info["reward_terms"] = {**terms, **{"_" + k: mask for k in terms}}
            info["_reward_terms"] = mask
        info["outcome"], info["_outcome"] = outcome, mask
        info["episode_step"], info["_episode_step"] = self.steps.copy(), mask
        return info

    # --- run-time parameters ------------------------------------------------------------------
    def _find(self, path: str) -> tuple[Plugin, str, str]:
        parts = path.removeprefix("env.").split(".")
        sections = {"actuators": self.actuators, "sensors": self.sensors, "observation": self.glues,
                    "dones": self.dones, "rewards": self.rewards}
        if len(parts) != 3 or parts[0] not in sections:
            raise ExperimentError("a run-time parameter is SECTION.NAME.PARAM", key=path,
                                  allowed="sections " + ", ".join(sections))
        section, key, param = parts
        found = {n.key: n.plugin for n in sections[section]}
        if key not in found:
            raise ExperimentError(f"no {section} entry of this name", key=path, given=key, allowed=", ".join(found))
        plugin = found[key]
        if param not in plugin.tunable:
            raise ExperimentError(f"{plugin.name} cannot change this parameter while running", key=path,
                                  given=param, allowed=", ".join(plugin.tunable) or "none")
        return plugin, param, f"env.{section}.{key}.{param}"

    def get_parameter(self, path: str) -> Any:
        plugin, param, _ = self._find(path)
        return getattr(plugin.params, param)

    def set_parameter(self, path: str, value: Any) -> None:
        """Set a tunable plugin parameter for all copies, checked by the plugin's model."""
        plugin, param, full = self._find(path)
        try:
            plugin.params = type(plugin.params).model_validate({**plugin.params.model_dump(), param: value})
        except ValidationError as exc:
            raise ExperimentError(exc.errors()[0]["msg"], key=full, given=value) from None
