"""A parameter curriculum: one value, moved block by block by the mean of an episode metric.

Pure bookkeeping, no RLlib: `ParameterCurriculum.update(env_steps, metric_sum, episodes)`
takes what the last training iteration sampled and returns the new value. Blocks are counted
in environment steps, so the schedule does not depend on the train batch size. An iteration
that completes several blocks applies the rule once per block, with that iteration's mean
(the episodes' finishing times within an iteration are not known); episodes of an iteration
that completes no block carry over to the next.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from corl_inspect.training_schema import CurriculumSpec


def next_value(value: float, metric_mean: float | None, spec: CurriculumSpec) -> float:
    """One block's rule: `step` added above `raise_above`, taken away below `lower_below`, clipped.
    No finished episode in the block (`None` or NaN) leaves the value alone."""
    if metric_mean is None or metric_mean != metric_mean:
        return value
    if metric_mean > spec.raise_above:
        value += spec.step
    elif metric_mean < spec.lower_below:
        value -= spec.step
    return min(max(value, spec.minimum), spec.maximum)


@dataclass
class CurriculumState:
    value: float
    steps_in_block: int = 0  # env steps sampled since the last block ended
    metric_sum: float = 0.0  # of episodes finished since the last block ended
    episodes: int = 0
    blocks: int = 0  # blocks completed so far


class ParameterCurriculum:
    def __init__(self, spec: CurriculumSpec, start: float, state: CurriculumState | None = None) -> None:
        self.spec = spec
        self.state = state or CurriculumState(value=min(max(start, spec.minimum), spec.maximum))

    @property
    def value(self) -> float:
        return self.state.value

    def update(self, env_steps: int, metric_sum: float, episodes: int) -> float:
        """Account for one iteration's sampling; returns the value for the next sampling."""
        s = self.state
        s.steps_in_block += int(env_steps)
        s.metric_sum += float(metric_sum)
        s.episodes += int(episodes)
        completed, s.steps_in_block = divmod(s.steps_in_block, self.spec.block_steps)
        if completed:
            mean = s.metric_sum / s.episodes if s.episodes else None
            for _ in range(completed):
                s.value = next_value(s.value, mean, self.spec)
            s.metric_sum, s.episodes = 0.0, 0
            s.blocks += completed
        return s.value

    def to_dict(self) -> dict:
        return asdict(self.state)

    @classmethod
    def from_dict(cls, spec: CurriculumSpec, data: dict) -> "ParameterCurriculum":
        return cls(spec, data["value"], CurriculumState(**data))
