"""Reward terms of the inspection task (the crash penalty is the framework's `done_reward`)."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from corl_inspect.plugin import Params, ReadsSource, Reward, SignalRef, Signals, read_signal


class ObservedPointsParams(Params):
    source: SignalRef
    weight: float = Field(description="reward per newly inspected point")


class ObservedPoints(ReadsSource, Reward):
    """`weight * new points` (0.1 per point in the paper)."""

    name = "observed_points"
    Params = ObservedPointsParams
    tunable = ("weight",)

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        return self.params.weight * read_signal(signals, self.params.source)


class DeltaVParams(Params):
    source: SignalRef
    weight: float = Field(ge=0, description="penalty w per m/s of delta-V (the curriculum drives it)")


class DeltaVPenalty(ReadsSource, Reward):
    """`-w * dV`, dV the step's delta-V in m/s."""

    name = "delta_v"
    Params = DeltaVParams
    tunable = ("weight",)

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        return -self.params.weight * read_signal(signals, self.params.source)
