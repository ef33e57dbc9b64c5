"""The shape of an experiment file, before plugin parameters are checked.

Each environment section maps a key (the component's name, used in signals, logs and
overrides) to `{plugin: NAME, ...parameters}`; the parameters are checked by that plugin's
own pydantic model (see `corl_inspect.experiment`).
"""
from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from corl_inspect.strict_model import Strict
from corl_inspect.training_schema import AlgorithmSpec, TrainingSpec

IDENTIFIER = r"^[A-Za-z_][A-Za-z0-9_]*$"
RESERVED_SOURCES = ("sim", "episode", "dones")

# section of `env` -> plugin kind it holds
SECTION_KINDS = {
    "actuators": "actuator",
    "sensors": "sensor",
    "observation": "glue",
    "dones": "done",
    "rewards": "reward",
}


Component = dict[str, Any]
Section = dict[str, Component]


class EnvSpec(Strict):
    """`env:` — the pieces of the environment, in the order they run."""

    simulator: Component
    actuators: Section = Field(min_length=1)
    sensors: Section = Field(default_factory=dict)
    observation: Section = Field(min_length=1)
    dones: Section = Field(default_factory=dict)
    rewards: Section = Field(default_factory=dict)
    info: dict[str, str] = Field(
        default_factory=dict, description="info key -> 'source.field' signal copied raw into every step's info"
    )


class MetricSpec(Strict):
    """One per-episode metric: an info key and how an episode reduces it."""

    info: str = Field(description="key of a per-step info value (see env.info)")
    reduce: Literal["last", "sum", "mean", "max", "min"]
    label: str | None = Field(None, description="name in tables and figures, with its unit")
    scale: float = Field(1.0, description="factor for tables and figures (e.g. 100 for a fraction in %)")


class EpisodeFigureSpec(Strict):
    """What the episode figure and animation draw: info keys for time series and the 3-D path,
    signals for a set of points that change colour when done."""

    position: str = Field(description="info key of the (3,) position to draw in 3-D, m")
    velocity: str | None = Field(None, description="info key of the (3,) velocity, m/s")
    progress: str | None = Field(None, description="info key of a fraction in [0, 1], shown in %")
    light_direction: str | None = Field(None, description="info key of a unit vector drawn as an arrow")
    points: str | None = Field(None, description="signal 'source.field' of (N, 3) points, m")
    points_done: str | None = Field(None, description="signal 'source.field' of (N,) booleans")


class ReportSpec(Strict):
    episode: EpisodeFigureSpec | None = None


class ExperimentSpec(Strict):
    """The whole experiment file."""

    name: str = Field(pattern=IDENTIFIER)
    description: str = ""
    plugins: list[str] = Field(default_factory=list, description="modules to import plugins from")
    env: EnvSpec
    metrics: dict[str, MetricSpec] = Field(default_factory=dict, description="per-episode metrics, logged by name")
    report: ReportSpec = Field(default_factory=ReportSpec)
    algorithm: AlgorithmSpec | None = None
    training: TrainingSpec | None = None
