"""The plugin kinds an environment is assembled from, and what each one must provide.

Every plugin works on whole batches: arrays whose first axis is the E environment copies.
A step passes through them in this order (see `corl_inspect.pipeline`):

    actions -> actuators -> filters -> simulator.step -> sensors -> dones -> rewards -> observation

Signals are what plugins read: `signals[source][field]`, an (E, ...) array, where `source` is
`"sim"` (the simulator's state), `"episode"` (the step count), `"dones"` (this step's done
flags), an actuator's or a sensor's key. A plugin reads its current parameters from
`self.params` at every call, so that a parameter set at run time (a curriculum) takes effect at
the next step.

The contract is explicit: each kind's methods are abstract, so a class that misses one is
refused when its module is registered; `inputs(params)` names the signals a plugin reads and is
checked before the plugin is built; `simulator_interface` names what a plugin needs of the
simulator beyond the `Simulator` methods, checked at assembly. Methods that return spaces only
return them: whatever they depend on is computed in `__init__`.
"""
from __future__ import annotations

import functools

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Annotated, Any, Callable, ClassVar

import numpy as np
from gymnasium import spaces
from pydantic import BaseModel, ConfigDict, Field

Signals = dict[str, dict[str, np.ndarray]]
SignalSpaces = dict[str, dict[str, spaces.Box]]

SignalRef = Annotated[str, Field(pattern=r"^[A-Za-z_]\w*\.[A-Za-z_]\w*$", description="a signal, 'source.field'")]
ComponentKey = Annotated[str, Field(pattern=r"^[A-Za-z_]\w*$", description="the key of another component")]


def read_signal(signals: Signals, ref: str) -> np.ndarray:
    """The (E, ...) array a `SignalRef` names."""
    source, field = _split_ref(ref)
    return signals[source][field]


@functools.lru_cache(maxsize=1024)
def _split_ref(ref: str) -> tuple[str, str]:
    """'camera.inspected' -> ('camera', 'inspected'), split once per name (read every step)."""
    source, field = ref.split(".", 1)
    return source, field


class ParameterError(ValueError):
    """What a plugin raises about a parameter, while it is built or while it runs: the framework
    turns it into the one `ExperimentError` naming the file that set the key, the key, what was
    given and what is allowed.

    `param`: the plugin's own parameter (`"brake_margin"`, `"speed_limit.base"`) or another
    component's by its full path (`"env.dones.crash.buffer"`); `weighs`: further parameters,
    the same way, that the problem depends on (each is named with its value and its file)."""

    def __init__(self, problem: str, param: str, *, given: Any = None, allowed: str | None = None,
                 weighs: tuple[str, ...] = ()) -> None:
        self.problem, self.param, self.given, self.allowed, self.weighs = problem, param, given, allowed, tuple(weighs)
        super().__init__(f"{param}: {problem}")


class Params(BaseModel):
    """Base of every plugin's parameter model: unknown keys are refused, values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass
class BuildContext:
    """What a plugin may look at while it is built: the batch size, the simulator, the spaces
    (per copy) of every signal built so far, `{source: {field: Box}}`, and `configured(section,
    key)`: the plugin name and checked parameters of any component of the experiment (e.g. a
    filter reading the radius at which a done fires), an ExperimentError if there is none."""

    num_envs: int
    simulator: "Simulator | None" = None
    signal_spaces: SignalSpaces = field(default_factory=dict)
    configured: Callable[[str, str], tuple[str, Params]] | None = None


class Plugin(ABC):
    """Base of all plugins. Subclasses set `kind`, `name` (the name used in YAML) and `Params`."""

    kind: ClassVar[str] = ""
    name: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    tunable: ClassVar[tuple[str, ...]] = ()  # parameters that may be set while running
    # a class (e.g. a typing.Protocol) of the attributes this plugin reads from the simulator,
    # beyond the Simulator methods; assembly refuses a simulator that lacks one
    simulator_interface: ClassVar[type | None] = None

    def __init__(self, params: Params, context: BuildContext) -> None:
        self.params = params
        self.num_envs = context.num_envs

    @classmethod
    def inputs(cls, params: Params) -> dict[str, str]:
        """Signals a plugin with these parameters reads, `{param name: "source.field"}`;
        assembly checks them against the signals built before it, then builds the plugin."""
        return {}


class ReadsSource:
    """Mixin for a plugin whose parameters name the signal it reads as `source`."""

    @classmethod
    def inputs(cls, params: Params) -> dict[str, str]:
        return {"source": params.source}


def interface_members(interface: type) -> list[str]:
    """The attribute and method names a class of annotations and methods (a Protocol) declares."""
    names: set[str] = set()
    for klass in interface.__mro__:
        if klass in (object,) or klass.__module__ == "typing":
            continue
        names |= set(vars(klass).get("__annotations__", {}))
        names |= {n for n, v in vars(klass).items() if callable(v) and not n.startswith("_")}
    return sorted(names)


def missing_members(obj: Any, interface: type) -> list[str]:
    """What `obj` lacks of `interface` (see `interface_members`)."""
    return [name for name in interface_members(interface) if not hasattr(obj, name)]


class Simulator(Plugin):
    """Holds the state of all E copies as arrays and advances them together."""

    kind = "simulator"

    @abstractmethod
    def state_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy space of each state array in `self.state`."""

    @property
    @abstractmethod
    def state(self) -> dict[str, np.ndarray]:
        """Named (E, ...) arrays, exposed to other plugins as `signals["sim"]`."""

    @abstractmethod
    def control_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy spaces of the controls `step` needs; the actuators must provide them all."""

    @abstractmethod
    def reset(self, mask: np.ndarray, rng: np.random.Generator, options: dict[str, Any] | None) -> None:
        """Draw new initial conditions for the copies where `mask` (E,) is True."""

    @abstractmethod
    def step(self, controls: dict[str, np.ndarray]) -> None:
        """Advance every copy by one time step under `controls` (the actuators' outputs)."""


class Actuator(Plugin):
    """Turns its slice of the action into controls for the simulator."""

    kind = "actuator"

    @abstractmethod
    def action_space(self) -> spaces.Box:
        """Per-copy space of this actuator's slice of the action."""

    @abstractmethod
    def control_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy spaces of the controls (also its signals)."""

    @abstractmethod
    def act(self, actions: np.ndarray) -> dict[str, np.ndarray]:
        """(E, k) finite actions -> named control arrays (E, ...)."""

    def action_for(self, controls: dict[str, np.ndarray]) -> np.ndarray:
        """(E, k) actions whose controls are `controls` (all of this actuator's, by name), the
        inverse of `act` where one exists. Optional: only a filter that teaches the policy
        (`algorithm.imitation`) needs it, for the actuators whose controls it filters."""
        raise NotImplementedError(f"{type(self).__name__} has no action_for (the inverse of act)")


class Filter(Plugin):
    """A safety filter between the actuators and the simulator's step (an entry of `env.filters`).

    It reads the signals of the state before the step (`sim`, `episode`, the actuators' controls)
    and may replace the simulator controls it names in `filtered_controls()`. Its signals
    (`output_spaces()`) are those controls as it passes them on, plus `intervened` (E,) bool and
    `correction` (E,) float, how far it moved the command (`correction_label` says in what);
    every experiment logs both per episode under `<key>_interventions` and `<key>_correction`.

    A filter that can teach the policy (`algorithm.imitation`, docs/training.md) also outputs
    `allowed_<control>` for each control it filters: what it would pass on were it guarding,
    also where it lets the desired command through (a shadow mode).
    """

    kind = "filter"
    ALLOWED_PREFIX: ClassVar[str] = "allowed_"
    correction_label: ClassVar[str] = "summed correction"

    @abstractmethod
    def filtered_controls(self) -> tuple[str, ...]:
        """Names of the simulator controls this filter outputs (each provided by an actuator)."""

    @abstractmethod
    def output_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy spaces of its signals: the filtered controls, `intervened` and `correction`."""

    @abstractmethod
    def apply(self, signals: Signals) -> dict[str, np.ndarray]:
        """The filtered controls (E, ...), `intervened` (E,) and `correction` (E,), for this step."""


class Sensor(Plugin):
    """Measures the simulation; may hold per-copy memory (cleared where a copy restarts).

    Measured a second time at an unchanged state, a sensor must leave the memory of the copies
    that did not start as it was (what it reports for them then is not used): a same-step
    restart (`Pipeline.restart`, the Stable-Baselines3 adapter) measures every copy again in a
    step where some restart. A function of the state, or a set that only grows with what is
    seen, is that; a memory that adds something on every call is not (count steps from
    `signals["episode"]["step"]` instead).
    """

    kind = "sensor"

    @abstractmethod
    def output_spaces(self) -> dict[str, spaces.Box]:
        """Per-copy space of each field this sensor outputs."""

    @abstractmethod
    def measure(self, signals: Signals, started: np.ndarray) -> dict[str, np.ndarray]:
        """Fields (E, ...) for this step; `started` (E,) marks copies whose episode begins now."""


class Observation(Plugin):
    """One slice of the observation vector, built from signals (an entry of `env.observation`)."""

    kind = "observation"

    @abstractmethod
    def space(self) -> spaces.Box:
        """Per-copy, one-dimensional space of this slice."""

    @abstractmethod
    def observe(self, signals: Signals) -> np.ndarray:
        """(E, d) float array."""


class Done(Plugin):
    """One reason for an episode to end; its YAML key names the outcome."""

    kind = "done"
    truncates: ClassVar[bool] = False  # True: a time limit (truncation), not a terminal state

    @abstractmethod
    def check(self, signals: Signals) -> np.ndarray:
        """(E,) bool: the episode ends now for these copies."""


class Reward(Plugin):
    """One named term of the reward; the step's reward is the sum of all terms."""

    kind = "reward"

    @abstractmethod
    def compute(self, signals: Signals, dones: dict[str, np.ndarray]) -> np.ndarray:
        """(E,) float reward of this step; `dones` are this step's done flags by key."""


PLUGIN_KINDS: tuple[type[Plugin], ...] = (Simulator, Actuator, Filter, Sensor, Observation, Done, Reward)
FILTER_FIELDS = ("intervened", "correction")  # the signals every filter publishes beside its controls
