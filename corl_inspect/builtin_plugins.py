"""Domain-free plugins every experiment may use: copy a state, scale a signal, a time limit, an
end when a signal exceeds a bound, a reward paid when a done fires, a reward proportional to a
signal."""
from __future__ import annotations

from typing import Literal, Union

import numpy as np
from gymnasium import spaces
from pydantic import Field

from corl_inspect.plugin import (
    BuildContext, ComponentKey, Done, Observation, ParameterError, Params, ReadsSource, Reward, Sensor, SignalRef, Signals, read_signal,
)


class SimStateParams(Params):
    field: str = Field(description="name of a simulator state array")


class SimState(Sensor):
    """A perfect sensor: outputs one simulator state array as `value`."""

    name = "sim_state"
    Params = SimStateParams

    def __init__(self, params: SimStateParams, context: BuildContext) -> None:
        super().__init__(params, context)
        known = context.simulator.state_spaces()
        if params.field not in known:
            raise ValueError(f"the simulator has no state {params.field!r}; it has {', '.join(known)}")
        self._space = known[params.field]

    def output_spaces(self) -> dict[str, spaces.Box]:
        return {"value": self._space}

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        return {"value": signals["sim"][self.params.field]}


class ScaledParams(Params):
    source: SignalRef
    scale: Union[float, list[float], Literal["high"]] = Field(
        1.0, description="factor, one factor per element, or 'high' to divide by the signal's upper bound"
    )


class Scaled(ReadsSource, Observation):
    """Observation slice `scale * signal`, flattened per copy."""

    name = "scaled"
    Params = ScaledParams

    def __init__(self, params: ScaledParams, context: BuildContext) -> None:
        super().__init__(params, context)
        source, field = params.source.split(".", 1)
        signal = context.signal_spaces[source][field]  # checked to exist before the build
        self._scale = self._factor(signal)
        self._space = self._scaled_space(signal)
        # one factor for every element: multiplied as a float64 number (the same products and
        # dtype as with the factor array, without broadcasting it over the copies)
        self._multiplier = self._scale[0] if np.all(self._scale == self._scale[0]) else self._scale
        self._read = (source, field)  # the source is not tunable: split once

    def _factor(self, space: spaces.Box) -> np.ndarray:
        size = int(np.prod(space.shape))
        scale = self.params.scale
        if scale == "high":
            high = np.ravel(np.broadcast_to(space.high, space.shape)).astype(float)
            if not np.all(np.isfinite(high) & (high > 0)):
                raise ValueError(f"scale 'high' needs a finite positive upper bound, {self.params.source} has {high}")
            return 1.0 / high
        factor = np.ravel(np.asarray(scale, dtype=float))
        if factor.size not in (1, size):
            raise ValueError(f"scale has {factor.size} factors; {self.params.source} has {size} elements")
        return np.broadcast_to(factor, (size,)).copy()

    def _scaled_space(self, src: spaces.Box) -> spaces.Box:
        with np.errstate(invalid="ignore"):
            ends = np.stack([np.ravel(np.broadcast_to(src.low, src.shape)) * self._scale,
                             np.ravel(np.broadcast_to(src.high, src.shape)) * self._scale])
        low, high = ends.min(0), ends.max(0)  # 0 * inf gives nan: such an end is unbounded
        low, high = np.where(np.isnan(low), -np.inf, low), np.where(np.isnan(high), np.inf, high)
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def space(self) -> spaces.Box:
        return self._space

    def observe(self, signals: Signals) -> np.ndarray:
        source, field = self._read
        value = signals[source][field]
        if value.ndim != 2:  # (E, K) already: flattening each copy changes nothing
            value = value.reshape(value.shape[0], -1)
        return value * self._multiplier


class MaxStepsParams(Params):
    steps: int = Field(gt=0, description="episode length limit, in steps")


class MaxSteps(Done):
    """Truncation once an episode has run `steps` steps."""

    name = "max_steps"
    Params = MaxStepsParams
    truncates = True
    tunable = ("steps",)

    def check(self, signals: Signals) -> np.ndarray:
        return signals["episode"]["step"] >= self.params.steps


class DoneRewardParams(Params):
    done: ComponentKey = Field(description="key of an entry under env.dones")
    value: float = Field(description="reward paid on the step that done fires")


class DoneReward(Reward):
    """`value` on the step where the named done fires (a crash penalty, a success bonus)."""

    name = "done_reward"
    Params = DoneRewardParams
    tunable = ("value",)

    @classmethod
    def inputs(cls, params: DoneRewardParams) -> dict[str, str]:
        return {"done": f"dones.{params.done}"}

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        return np.where(dones[self.params.done], self.params.value, 0.0)


class WeightedSignalParams(Params):
    source: SignalRef = Field(description="an (E,) signal, e.g. a filter's intervened or correction")
    weight: float = Field(description="reward per unit of the signal, each step (negative: a penalty)")


class WeightedSignal(ReadsSource, Reward):
    """`weight * signal` each step (a penalty on a safety filter's interventions, for example)."""

    name = "weighted_signal"
    Params = WeightedSignalParams
    tunable = ("weight",)

    def __init__(self, params: WeightedSignalParams, context: BuildContext) -> None:
        super().__init__(params, context)
        check_scalar_signal(params.source, context)

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        return self.params.weight * read_signal(signals, self.params.source).astype(np.float64)


def check_scalar_signal(ref: str, context: BuildContext) -> None:
    """A ParameterError on `source` unless the signal `ref` is one number per copy."""
    source, field = ref.split(".", 1)
    shape = context.signal_spaces[source][field].shape
    if shape != ():
        raise ParameterError(f"the signal is not one number per copy (its shape per copy is {shape})", "source",
                             given=ref, allowed="an (E,) signal: one number or flag per copy")


class SignalAboveParams(Params):
    source: SignalRef = Field(description="an (E,) signal, e.g. a filter's proposed_correction")
    above: float = Field(allow_inf_nan=False, description="the episode ends on the step the signal exceeds this "
                                                          "(strictly)")
    enabled: bool = Field(True, description="false: never fires (an evaluation without this ending)")


class SignalAbove(ReadsSource, Done):
    """Ends an episode (terminal, not a truncation) on the step an (E,) signal exceeds `above`:
    for example the step on which a safety filter would have had to correct the command, so
    that leaving the filter's safe set ends a training episode as a crash does."""

    name = "signal_above"
    Params = SignalAboveParams
    tunable = ("above", "enabled")

    def __init__(self, params: SignalAboveParams, context: BuildContext) -> None:
        super().__init__(params, context)
        check_scalar_signal(params.source, context)

    def check(self, signals: Signals) -> np.ndarray:
        if not self.params.enabled:
            return np.zeros(self.num_envs, dtype=bool)
        return read_signal(signals, self.params.source) > self.params.above


PLUGINS = (SimState, Scaled, MaxSteps, DoneReward, WeightedSignal, SignalAbove)
