"""Why an inspection episode ends: crash, lost, success (the time limit is `max_steps`)."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from corl_inspect.plugin import BuildContext, ComponentKey, Done, Params, ReadsSource, SignalRef, Signals, read_signal
from plugins.inspection.chief import SphericalChief
from plugins.inspection.geometry import norm_rows_above, norm_rows_below


class CrashParams(Params):
    source: SignalRef = Field(description="deputy position signal, m")
    buffer: float = Field(ge=0, description="margin b over the chief's radius, m")


class Crash(ReadsSource, Done):
    """`|p_a| < r_c + b`: too close to the chief."""

    name = "crash"
    Params = CrashParams
    tunable = ("buffer",)
    simulator_interface = SphericalChief

    def __init__(self, params: CrashParams, context: BuildContext) -> None:
        super().__init__(params, context)
        self._chief_radius = context.simulator.chief_radius

    def check(self, signals: Signals) -> np.ndarray:
        return norm_rows_below(read_signal(signals, self.params.source), self._chief_radius + self.params.buffer)


class LostParams(Params):
    source: SignalRef = Field(description="deputy position signal, m")
    max_distance: float = Field(gt=0, description="distance from the chief's centre that ends the episode, m")


class Lost(ReadsSource, Done):
    """`|p_a| > max_distance`: the deputy has left."""

    name = "lost"
    Params = LostParams
    tunable = ("max_distance",)

    def check(self, signals: Signals) -> np.ndarray:
        return norm_rows_above(read_signal(signals, self.params.source), self.params.max_distance)


class AllInspectedParams(Params):
    camera: ComponentKey = Field(description="key of the inspection camera sensor")


class AllInspected(Done):
    """Success: every point of the chief is inspected."""

    name = "all_inspected"
    Params = AllInspectedParams

    @classmethod
    def inputs(cls, params: AllInspectedParams) -> dict[str, str]:
        return {"camera": f"{params.camera}.remaining"}

    def check(self, signals: Signals) -> np.ndarray:
        return signals[self.params.camera]["remaining"] == 0
