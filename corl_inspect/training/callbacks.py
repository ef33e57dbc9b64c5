"""RLlib callback run in the env runners: each finished episode's metrics, logged by name.

The env reports an ended episode's return, length and metrics in `info["episode"]` and its
outcome in `info["outcome"]`; this logs their per-iteration means (`episode/<name>`,
`outcome/<name>` as rates) and, for each curriculum, the sum and count of its metric.
"""
from __future__ import annotations

from ray.rllib.callbacks.callbacks import RLlibCallback


class EpisodeMetrics(RLlibCallback):
    def on_episode_end(self, *, episode, env_runner=None, metrics_logger=None, **kwargs) -> None:
        info = episode.get_infos(-1)
        if metrics_logger is None or "episode" not in info:
            return
        env_config = env_runner.config.env_config
        for name, value in info["episode"].items():
            metrics_logger.log_value(("episode", name), float(value), reduce="mean")
        for outcome in env_config.get("outcomes", ()):
            metrics_logger.log_value(("outcome", outcome), float(info["outcome"] == outcome), reduce="mean")
        for name, metric in env_config.get("curricula", {}).items():
            metrics_logger.log_value(("curriculum_sums", name), float(info["episode"][metric]), reduce="sum")
            metrics_logger.log_value(("curriculum_counts", name), 1.0, reduce="sum")
