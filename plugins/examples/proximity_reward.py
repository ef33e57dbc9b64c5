"""An example reward plugin: a small bonus for every step spent within a band of distances.

Used by experiments/example_proximity_reward.yaml and walked through in docs/plugins.md.
"""
from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from corl_inspect.plugin import ReadsSource, Params, Reward, SignalRef, Signals, read_signal


class ProximityBandParams(Params):
    source: SignalRef = Field(description="position signal, m")
    low: float = Field(ge=0, description="inner edge of the band, m")
    high: float = Field(gt=0, description="outer edge of the band, m")
    weight: float = Field(description="reward per step inside the band")

    @model_validator(mode="after")
    def _ordered(self):
        if self.low >= self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        return self


class ProximityBand(ReadsSource, Reward):  # ReadsSource: inputs() names `source`
    """`weight` on each step where low <= |position| <= high, else 0."""

    name = "proximity_band"
    Params = ProximityBandParams
    tunable = ("weight",)

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        distance = np.linalg.norm(read_signal(signals, self.params.source), axis=1)
        inside = (distance >= self.params.low) & (distance <= self.params.high)
        return np.where(inside, self.params.weight, 0.0)


PLUGINS = (ProximityBand,)
