"""A plugin that fails on purpose, to see how a sweep copes with a broken trial.

`fail_on_first_start` raises at the env's first reset if a copy starts with the deputy's
position component `axis` above `above` (m). Which seeds fail is then fixed by their first
initial conditions; later episodes never fail.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import Params, Sensor, Signals


class FailOnStartParams(Params):
    axis: int = Field(ge=0, le=2)
    above: float


class FailOnStart(Sensor):
    name = "fail_on_first_start"
    Params = FailOnStartParams

    def __init__(self, params, context) -> None:
        super().__init__(params, context)
        self._first = True

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        first, self._first = self._first, False
        position = signals["sim"]["position"][started, self.params.axis]
        if first and (position > self.params.above).any():
            raise RuntimeError(f"injected fault: an episode started at position[{self.params.axis}] = "
                               f"{position.max():.2f} m > {self.params.above} m")
        return {}


PLUGINS = (FailOnStart,)
