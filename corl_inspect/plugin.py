"""The plugin kinds an environment is assembled from, and what each one must provide.

Every plugin works on whole batches: arrays whose first axis is the E environment copies.
A step passes through them in this order (see `corl_inspect.pipeline`):

    actions -> actuators -> simulator.step -> sensors -> dones -> rewards -> glues (observation)

Signals are what plugins read: `signals[source][field]`, an (E, ...) array, where `source` is
`"sim"` (the simulator's state), `"episode"` (the step count), an actuator's or a sensor's key.
A plugin reads its current parameters from `self.params` at every call, so that a parameter
set at run time (a curriculum) takes effect at the next step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar

import numpy as np
from gymnasium import spaces
from pydantic import BaseModel, ConfigDict, Field

Signals = dict[str, dict[str, np.ndarray]]

SignalRef = Annotated[str, Field(pattern=r"^[A-Za-z_]\w*\.[A-Za-z_]\w*$", description="a signal, 'source.field'")]
ComponentKey = Annotated[str, Field(pattern=r"^[A-Za-z_]\w*$", description="the key of another component")]


def read_signal(signals: Signals, ref: str) -> np.ndarray:
    """The (E, ...) array a `SignalRef` names."""
    source, field = ref.split(".", 1)
    return signals[source][field]


class Params(BaseModel):
    """Base of every plugin's parameter model: unknown keys are refused, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass
class BuildContext:
    """What a plugin may look at while it is built: the batch size, the simulator, and the
    spaces (per copy) of every signal built so far, `{source: {field: Box}}`."""

    num_envs: int
    simulator: "Simulator | None" = None
    signal_spaces: dict[str, dict[str, spaces.Box]] = field(default_factory=dict)


class Plugin:
    """Base of all plugins. Subclasses set `kind`, `name` (the name used in YAML) and `Params`."""

    kind: ClassVar[str] = ""
    name: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    tunable: ClassVar[tuple[str, ...]] = ()  # parameters that may be set while running

    def __init__(self, params: Params, context: BuildContext) -> None:
        self.params = params
        self.num_envs = context.num_envs

    def inputs(self) -> dict[str, str]:
        """Signals this plugin reads, `{param name: "source.field"}`, checked when it is built."""
        return {}


class ReadsSource:
    """Mixin for a plugin whose parameters name the signal it reads as `source`."""

    def inputs(self) -> dict[str, str]:
        return {"source": self.params.source}


class Simulator(Plugin):
    """Holds the state of all E copies as arrays and advances them together."""

    kind = "simulator"

    def state_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy space of each state array in `self.state`."""
        raise NotImplementedError

    @property
    def state(self) -> dict[str, np.ndarray]:
        """Named (E, ...) arrays, exposed to other plugins as `signals["sim"]`."""
        raise NotImplementedError

    def control_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy spaces of the controls `step` needs; the actuators must provide them all."""
        raise NotImplementedError

    def reset(self, mask: np.ndarray, rng: np.random.Generator, options: dict[str, Any] | None) -> None:
        """Draw new initial conditions for the copies where `mask` (E,) is True."""
        raise NotImplementedError

    def step(self, controls: dict[str, np.ndarray]) -> None:
        """Advance every copy by one time step under `controls` (the actuators' outputs)."""
        raise NotImplementedError


class Actuator(Plugin):
    """Turns its slice of the action into controls for the simulator."""

    kind = "actuator"

    def action_space(self) -> spaces.Box:
        """Per-copy space of this actuator's slice of the action."""
        raise NotImplementedError

    def control_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy spaces of the controls (also its signals)."""
        raise NotImplementedError

    def act(self, actions: np.ndarray) -> dict[str, np.ndarray]:
        """(E, k) finite actions -> named control arrays (E, ...)."""
        raise NotImplementedError


class Sensor(Plugin):
    """Measures the simulation; may hold per-copy memory (cleared where a copy restarts)."""

    kind = "sensor"

    def output_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy space of each field this sensor outputs."""
        raise NotImplementedError

    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        """Fields (E, ...) for this step; `started` (E,) marks copies whose episode begins now."""
        raise NotImplementedError


class Glue(Plugin):
    """One slice of the observation vector, built from signals."""

    kind = "glue"

    def space(self, signal_spaces: dict[str, dict[str, spaces.Box]]) -> spaces.Box:
        """Per-copy, one-dimensional space of this slice."""
        raise NotImplementedError

    def observe(self, signals: Signals) -> np.ndarray:
        """(E, d) float array."""
        raise NotImplementedError


class Done(Plugin):
    """One reason for an episode to end; its YAML key names the outcome."""

    kind = "done"
    truncates: ClassVar[bool] = False  # True: a time limit (truncation), not a terminal state

    def check(self, signals: Signals) -> np.ndarray:
        """(E,) bool: the episode ends now for these copies."""
        raise NotImplementedError


class Reward(Plugin):
    """One named term of the reward; the step's reward is the sum of all terms."""

    kind = "reward"

    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        """(E,) float reward of this step; `dones` are this step's done flags by key."""
        raise NotImplementedError


PLUGIN_KINDS: tuple[type[Plugin], ...] = (Simulator, Actuator, Sensor, Glue, Done, Reward)
