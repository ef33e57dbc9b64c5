"""RLlib callback run in the env runners: each finished episode's metrics, logged by name.

The env reports an ended episode's return, length and metrics in `info["episode"]` (gymnasium's
`r`, `l` beside the metrics: `episodes.episode_columns` names them) and its outcome in
`info["outcome"]`; this logs their per-iteration means (`episode/<column>`,
`outcome/<name>` as rates) and, for each curriculum, the sum and count of its metric.
"""
from __future__ import annotations

from ray.rllib.callbacks.callbacks import RLlibCallback

from corl_inspect.episodes import episode_columns
from corl_inspect.training.rllib_env import experiment_of


class EpisodeMetrics(RLlibCallback):
    def __init__(self) -> None:
        super().__init__()
        self._outcomes: tuple[str, ...] | None = None
        self._curricula: dict[str, str] = {}  # curriculum name -> the metric it follows

    def _learn_experiment(self, env_runner) -> None:
        experiment = experiment_of(env_runner.config.env_config)
        self._outcomes = experiment.outcomes
        self._curricula = {name: c.metric for name, c in experiment.curricula.items()}

    def on_episode_end(self, *, episode, env_runner=None, metrics_logger=None, **kwargs) -> None:
        info = episode.get_infos(-1)
        if metrics_logger is None or "episode" not in info:
            return
        if self._outcomes is None:
            self._learn_experiment(env_runner)
        columns = episode_columns(info["episode"])
        for name, value in columns.items():
            metrics_logger.log_value(("episode", name), float(value), reduce="mean")
        for outcome in self._outcomes:
            metrics_logger.log_value(("outcome", outcome), float(info["outcome"] == outcome), reduce="mean")
        for name, metric in self._curricula.items():
            metrics_logger.log_value(("curriculum_sums", name), float(columns[metric]), reduce="sum")
            metrics_logger.log_value(("curriculum_counts", name), 1.0, reduce="sum")
