"""Record whole episodes of a policy for figures: the experiment's `report.episode` quantities,
the actions, and the state of a set of points, at every step."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from corl_inspect.experiment import Experiment
from corl_inspect.plugin import read_signal
from corl_inspect.rollout import Policy
from corl_inspect.schema import EpisodeFigureSpec
from corl_inspect.vector_env import ExperimentVectorEnv


@dataclass
class EpisodeRecord:
    episode: int  # index of the seeded start
    outcome: str
    time: np.ndarray  # (T,) s if the env reports `time`, else steps
    position: np.ndarray  # (T, 3)
    velocity: np.ndarray | None
    progress: np.ndarray | None  # (T,) fraction
    light: np.ndarray | None  # (T, 3)
    actions: np.ndarray  # (T, k), the action taken after each recorded state (zeros at the end)
    points: np.ndarray | None  # (N, 3)
    done: np.ndarray | None  # (T, N) bool
    interventions: dict[str, np.ndarray]  # filter key -> (T,) bool: it changed the command that led here
    time_label: str = "time [s]"  # "step" where the env reports no time
    # filter key -> {control: (desired (T, k), passed (T, k))}: the actuator's control and what the
    # filter passed to the plant, for the command that led to each frame (zeros at the start)
    controls: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)


def record_episodes(experiment: Experiment, policy: Policy, episodes: list[int], seed: int) -> list[EpisodeRecord]:
    """The first episode of each chosen copy, from the seeded starts that evaluation uses.
    Frame k is the state after k steps; its action is the one taken from it (zeros at the end)."""
    spec: EpisodeFigureSpec = experiment.report.episode
    env = ExperimentVectorEnv(experiment, num_envs=max(episodes) + 1, seed=seed)
    chosen = np.array(episodes)
    obs, info = env.reset(seed=seed)
    filters = [c.key for c in experiment.section("filters")]
    # each filtered control -> the actuator that provides it (the command the policy asked for)
    guarded = {f.key: {name: next(a.key for a in env.pipeline.actuators if name in a.plugin.control_spaces())
                       for name in f.plugin.filtered_controls()} for f in env.pipeline.filters}
    frames = [_frame(info, env.pipeline.last_signals, spec, chosen, filters, guarded, start=True)]
    end = np.full(len(chosen), -1)
    outcome = [""] * len(chosen)
    while (end < 0).any():
        action = np.asarray(policy(obs))
        frames[-1]["actions"] = action[chosen]
        obs, _, terminated, truncated, info = env.step(action)
        frames.append(_frame(info, env.pipeline.last_signals, spec, chosen, filters, guarded))
        for i in np.flatnonzero((terminated | truncated)[chosen] & (end < 0)):
            end[i], outcome[i] = len(frames) - 1, str(info["outcome"][chosen[i]])
    frames[-1]["actions"] = np.zeros_like(frames[0]["actions"])
    time_label = "time [s]" if "time" in info else "step"
    return [_record(frames[: end[i] + 1], i, int(e), outcome[i], time_label) for i, e in enumerate(chosen)]


def _frame(info, signals, spec: EpisodeFigureSpec, chosen, filters: list[str],
           guarded: dict[str, dict[str, str]], start: bool = False) -> dict:
    def grab(key):
        return None if key is None else np.array(info[key])[chosen]

    def signal(ref):
        return None if ref is None else np.array(read_signal(signals, ref))[chosen]

    return {
        "time": grab("time") if "time" in info else grab("episode_step"),
        "position": grab(spec.position), "velocity": grab(spec.velocity), "progress": grab(spec.progress),
        "light": grab(spec.light_direction), "points": signal(spec.points), "done": signal(spec.points_done),
        "interventions": {key: grab(f"{key}_intervened") for key in filters},
        "controls": {key: {name: tuple(np.zeros_like(c) if start else c for c in (
            np.array(signals[actuator][name])[chosen], np.array(signals[key][name])[chosen]))
            for name, actuator in names.items()} for key, names in guarded.items()},
    }


def _record(frames: list[dict], i: int, episode: int, outcome: str, time_label: str) -> EpisodeRecord:
    def stack(key):
        return None if frames[0][key] is None else np.stack([f[key][i] for f in frames])

    points = None if frames[0]["points"] is None else frames[0]["points"][i]
    interventions = {key: np.stack([f["interventions"][key][i] for f in frames]) for key in frames[0]["interventions"]}
    controls = {key: {name: tuple(np.stack([f["controls"][key][name][j][i] for f in frames]) for j in (0, 1))
                      for name in names} for key, names in frames[0]["controls"].items()}
    return EpisodeRecord(episode, outcome, stack("time"), stack("position"), stack("velocity"), stack("progress"),
                         stack("light"), stack("actions"), points, stack("done"), interventions, time_label, controls)
