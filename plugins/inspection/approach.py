"""Range and range rate to the chief's centre: the closing motion a braking decision turns on."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import Params, Sensor, SignalRef, Signals, read_signal
from plugins.inspection.geometry import norm_rows, range_rate


class ApproachParams(Params):
    position: SignalRef = Field(description="deputy position relative to the chief's centre, m, e.g. position.value")
    velocity: SignalRef = Field(description="deputy velocity, m/s, e.g. velocity.value")


class Approach(Sensor):
    """Outputs `range` (E,) m = |p| and `range_rate` (E,) m/s = d|p|/dt = p.v / |p|, negative
    while the deputy closes on the chief. Both are functions of the state a network sees as six
    Cartesian values already; given as two, the one distance and speed that decide a crash are
    the network's inputs instead of a product it has to learn from the few crashing episodes."""

    name = "approach"
    Params = ApproachParams

    @classmethod
    def inputs(cls, params: ApproachParams) -> dict[str, str]:
        return {"position": params.position, "velocity": params.velocity}

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"range": spaces.Box(0.0, np.inf, (), np.float64),
                "range_rate": spaces.Box(-np.inf, np.inf, (), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        position, velocity = read_signal(signals, self.params.position), read_signal(signals, self.params.velocity)
        return {"range": norm_rows(position), "range_rate": range_rate(position, velocity)}
