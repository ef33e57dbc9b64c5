"""The shape of an experiment file, before plugin parameters are checked.

Each environment section maps a key (the component's name, used in signals, logs and
overrides) to `{plugin: NAME, ...parameters}`; the parameters are checked by that plugin's
own pydantic model (see `corl_inspect.experiment`).
"""
from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from corl_inspect.errors import ExperimentError
from corl_inspect.strict_model import Strict
from corl_inspect.training_schema import AlgorithmSpec, TrainingSpec

IDENTIFIER = r"^[A-Za-z_][A-Za-z0-9_]*$"
RESERVED_SOURCES = ("sim", "episode", "dones")
IMITATION_TARGET, IMITATION_ACTIVE = "imitation_target", "imitation_active"  # a teaching filter's (corl_inspect.teacher)
RESERVED_INFO = ("episode", "outcome", "episode_step", "reward_terms", IMITATION_TARGET,
                 IMITATION_ACTIVE)  # keys the env writes into info itself
# names an episode's row already has: gymnasium's r, l, t, the columns return and length, and
# what a rollout or evaluation row adds (copy, outcome, seed, episode, checkpoint)
RESERVED_METRICS = ("r", "l", "t", "return", "length", "copy", "outcome", "seed", "episode", "checkpoint")
REWARD_TERMS = "reward_terms"  # info key of each step's reward terms by key; `reward_terms.<key>` for a metric


def reward_term_info(key: str) -> str:
    """The info key a metric reads for the reward term `key`."""
    return f"{REWARD_TERMS}.{key}"


def reward_term_metric(key: str) -> str:
    """The name of the episode sum of the reward term `key`, logged for every experiment."""
    return f"reward_{key}"
SOURCE_SECTIONS = ("actuators", "filters", "sensors")  # sections whose keys name signal sources

# section of `env` -> plugin kind it holds, in the order the sections are built and run
# (the simulator comes first, in a section of its own); the one list of sections
SECTION_KINDS = {
    "actuators": "actuator",
    "filters": "filter",
    "sensors": "sensor",
    "observation": "observation",
    "dones": "done",
    "rewards": "reward",
}


def split_parameter_path(path: str) -> tuple[str, str, str]:
    """'rewards.delta_v.weight' (or 'env.rewards.delta_v.weight') -> (section, key, param)."""
    parts = path.removeprefix("env.").split(".")
    if len(parts) != 3 or parts[0] not in SECTION_KINDS:
        raise ExperimentError("a run-time parameter is SECTION.NAME.PARAM", key=path,
                              allowed="sections " + ", ".join(SECTION_KINDS))
    section, key, param = parts
    return section, key, param


RawComponent = dict[str, Any]  # `{plugin: NAME, ...parameters}`, checked later by the plugin's Params
RawSection = dict[str, RawComponent]


class EnvSpec(Strict):
    """`env:` — the pieces of the environment, in the order they run."""

    simulator: RawComponent
    actuators: RawSection = Field(min_length=1)
    filters: RawSection = Field(default_factory=dict, description="safety filters on the controls, in order")
    sensors: RawSection = Field(default_factory=dict)
    observation: RawSection = Field(min_length=1)
    dones: RawSection = Field(default_factory=dict)
    rewards: RawSection = Field(default_factory=dict)
    info: dict[str, str] = Field(
        default_factory=dict, description="info key -> 'source.field' signal copied raw into every step's info"
    )
    check_outputs: Literal["first", "always", "never"] = Field(
        "first", description="when plugin outputs are checked against their declared spaces: each plugin's first "
        "output, every step, or never")


REDUCES = ("last", "sum", "mean", "max", "min")  # how an episode may reduce a metric's per-step values


class MetricSpec(Strict):
    """One per-episode metric: an info key and how an episode reduces it."""

    info: str = Field(description="key of a per-step info value (see env.info)")
    reduce: Literal[REDUCES]
    label: str | None = Field(None, description="name in tables and figures, with its unit")
    scale: float = Field(1.0, description="factor for tables and figures (e.g. 100 for a fraction in %)")
    better: Literal["higher", "lower"] | None = Field(None, description="which way is better: compare marks the "
                                                      "best run per column (unset: none marked)")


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
    status: list[str] = Field(default_factory=list, description="episode columns (metrics, return, length) of the "
                              "last in-training evaluation that the sweep's status table shows (default: the "
                              "curricula's metrics and the return)")


class ExperimentSpec(Strict):
    """The whole experiment file."""

    name: str = Field(pattern=IDENTIFIER)
    description: str = ""
    plugins: list[str] = Field(default_factory=list, description="modules to import plugins from")
    env: EnvSpec
    metrics: dict[str, MetricSpec] = Field(default_factory=dict, description="per-episode metrics, logged by name")
    report: ReportSpec = Field(default_factory=ReportSpec)
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="KEY (as --set takes it) -> values: "
                                       "every combination is a variant, trained for every seed")
    algorithm: AlgorithmSpec | None = None
    training: TrainingSpec | None = None
