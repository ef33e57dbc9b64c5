"""A plugin module outside the package, named by its file in speed_limit.yaml (docs/plugins.md):
a sensor, a reward and a done, each working on whole batches of E copies."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import Done, Params, ReadsSource, Reward, Sensor, SignalRef, Signals, read_signal


class SpeedParams(Params):
    source: SignalRef = Field(description="velocity signal, m/s")


class Speed(ReadsSource, Sensor):
    """`speed` (E,): the magnitude of the velocity signal, m/s."""

    name = "speed"
    Params = SpeedParams

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"speed": spaces.Box(0.0, np.inf, (), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        return {"speed": np.linalg.norm(read_signal(signals, self.params.source), axis=1)}


class OverSpeedParams(Params):
    source: SignalRef = Field(description="speed signal, m/s")
    limit: float = Field(gt=0, description="speed above which the term applies, m/s")
    weight: float = Field(ge=0, description="penalty per m/s above the limit, each step")


class OverSpeed(ReadsSource, Reward):
    """`-weight * max(0, speed - limit)` each step."""

    name = "over_speed"
    Params = OverSpeedParams
    tunable = ("weight",)

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        excess = read_signal(signals, self.params.source) - self.params.limit
        return -self.params.weight * np.maximum(excess, 0.0)


class TooFastParams(Params):
    source: SignalRef = Field(description="speed signal, m/s")
    limit: float = Field(gt=0, description="speed that ends the episode, m/s")


class TooFast(ReadsSource, Done):
    """Ends the episode (terminates) when the speed exceeds `limit`."""

    name = "too_fast"
    Params = TooFastParams

    def check(self, signals: Signals) -> np.ndarray:
        return read_signal(signals, self.params.source) > self.params.limit


PLUGINS = (Speed, OverSpeed, TooFast)
