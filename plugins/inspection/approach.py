"""The closing motion a braking decision turns on: range and range rate to the chief's centre, and the
closest approach of the coasting path."""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import Params, Sensor, SignalRef, Signals, read_signal
from plugins.inspection.geometry import closest_approach, norm_rows, range_rate


class ApproachParams(Params):
    position: SignalRef = Field(description="deputy position relative to the chief's centre, m, e.g. position.value")
    velocity: SignalRef = Field(description="deputy velocity, m/s, e.g. velocity.value")


class _MotionSensor(Sensor):
    """A sensor of the deputy's position (E, 3) m and velocity (E, 3) m/s, read from the signals
    its parameters name."""

    @classmethod
    def inputs(cls, params: ApproachParams) -> dict[str, str]:
        return {"position": params.position, "velocity": params.velocity}

    def motion(self, signals: Signals) -> tuple[np.ndarray, np.ndarray]:
        return read_signal(signals, self.params.position), read_signal(signals, self.params.velocity)


class Approach(_MotionSensor):
    """Outputs `range` (E,) m = |p| and `range_rate` (E,) m/s = d|p|/dt = p.v / |p|, negative
    while the deputy closes on the chief. Both are functions of the state a network sees as six
    Cartesian values already; given as two, the one distance and speed that decide a crash are
    the network's inputs instead of a product it has to learn from the few crashing episodes."""

    name = "approach"
    Params = ApproachParams

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"range": spaces.Box(0.0, np.inf, (), np.float64),
                "range_rate": spaces.Box(-np.inf, np.inf, (), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        position, velocity = self.motion(signals)
        return {"range": norm_rows(position), "range_rate": range_rate(position, velocity)}


class ClosestApproachParams(ApproachParams):
    horizon: float = Field(gt=0, description="s: how far ahead the coasting path is followed")


class ClosestApproach(_MotionSensor):
    """Outputs `distance` (E,) m, the least distance to the chief's centre if the deputy coasted
    on a straight line for the next `horizon` s, and `time` (E,) s, when it is reached (0 while
    moving away). A head-on approach and a fly-by at the same range and closing speed differ here
    and nowhere else in the state's simple functions: the policies trained in shadow mode crash
    alone on head-on approaches their critic values like fly-bys (docs/results.md, "Safety").
    The straight line ignores the CW terms, which bend a path by about n t (0.3 rad at 300 s)."""

    name = "closest_approach"
    Params = ClosestApproachParams

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"distance": spaces.Box(0.0, np.inf, (), np.float64),
                "time": spaces.Box(0.0, self.params.horizon, (), np.float64)}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        distance, time = closest_approach(*self.motion(signals), self.params.horizon)
        return {"distance": distance, "time": time}
