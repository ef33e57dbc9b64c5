"""`read_experiment`: files and overrides -> an immutable `Experiment`, shape and parameters checked.

Each check fails with one `ExperimentError` that names the file, the key path, what was given
and what is allowed: the file's shape (`schema`) and each plugin's own parameters (its
pydantic model). Reading builds nothing that outlives the call.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence, get_args, get_origin

import yaml
from pydantic import ValidationError

from corl_inspect.errors import ExperimentError, key_path
from corl_inspect.parameter_errors import parameter_error
from corl_inspect.plugin import ParameterError, Params, Plugin
from corl_inspect.registry import Registry
from corl_inspect.schema import (
    IDENTIFIER, RESERVED_INFO, RESERVED_METRICS, RESERVED_SOURCES, SECTION_KINDS, SOURCE_SECTIONS, ExperimentSpec, MetricSpec, ReportSpec,
    reward_term_info, reward_term_metric, split_parameter_path,
)
from corl_inspect.training_schema import AlgorithmSpec, TrainingSpec
from corl_inspect.yaml_loader import Origins, apply_override, leaf_paths, load_yaml, origin_of


@dataclass(frozen=True)
class Component:
    """One configured plugin: where it sits in the file, its class and its checked parameters."""

    section: str  # "simulator", "rewards", ...
    key: str  # its name within the section
    plugin: type[Plugin]
    params: Params

    @property
    def path(self) -> str:
        return "env.simulator" if self.section == "simulator" else f"env.{self.section}.{self.key}"


@dataclass(frozen=True)
class Measure:
    """How tables and figures show one episode column: its label (with the unit) and a factor."""

    label: str
    scale: float = 1.0
    better: str | None = None  # "higher", "lower", or None: which way compare marks the best


EPISODE_TOTALS = {"return": Measure("total reward", better="higher"), "length": Measure("episode length [steps]")}  # beside the metrics


@dataclass(frozen=True)
class Experiment:
    """A checked experiment and the facts derived from it, each computed here and nowhere else."""

    name: str
    data: Mapping[str, Any]  # the resolved file content, after extends, includes and overrides
    origins: Origins
    registry: Registry
    components: Mapping[str, tuple[Component, ...]]  # "simulator" and each section -> components in file order
    info: Mapping[str, str]  # info key -> "source.field"
    metrics: Mapping[str, MetricSpec]  # per-episode metric name -> its spec
    term_metrics: Mapping[str, MetricSpec] = field(default_factory=dict)  # reward_<key> -> each reward term's sum
    check_outputs: str = "first"  # env.check_outputs
    algorithm: AlgorithmSpec | None = None
    training: TrainingSpec | None = None
    report: ReportSpec = field(default_factory=ReportSpec)

    @property
    def simulator(self) -> Component:
        return self.components["simulator"][0]

    def section(self, name: str) -> tuple[Component, ...]:
        return self.components[name]

    @property
    def outcomes(self) -> tuple[str, ...]:
        """The outcome names: the keys of `env.dones`, in file order (the first that fires wins)."""
        return tuple(c.key for c in self.section("dones"))

    @property
    def episode_metrics(self) -> Mapping[str, MetricSpec]:
        """Every per-episode metric the env accumulates: the file's (and filters') metrics, then
        the sum of each reward term."""
        return {**self.metrics, **self.term_metrics}

    @property
    def episode_columns(self) -> tuple[str, ...]:
        """What every finished episode reports: return, length (steps), each metric, then each
        reward term's sum."""
        return (*EPISODE_TOTALS, *self.metrics, *self.term_metrics)

    @property
    def reported_columns(self) -> tuple[str, ...]:
        """The episode columns tables and curve figures show: each metric, then the return."""
        return (*self.metrics, "return")

    def measure(self, name: str) -> Measure:
        """Label and scale of an episode column (a metric's own, or the defaults of return and length)."""
        if name in self.episode_metrics:
            spec = self.episode_metrics[name]
            return Measure(spec.label or name, spec.scale, spec.better)
        return EPISODE_TOTALS.get(name, Measure(name))

    @property
    def curricula(self) -> Mapping[str, Any]:
        """Curriculum name -> its spec (none without a training section)."""
        return self.training.curricula if self.training else {}

    @property
    def teacher(self) -> str | None:
        """The key of the filter that teaches the policy (`algorithm.imitation.filter`), or None."""
        imitation = self.algorithm.imitation if self.algorithm else None
        return imitation.filter if imitation else None

    @property
    def evaluation_overrides(self) -> tuple[str, ...]:
        """`training.evaluation.overrides`: how the evaluation env differs from the training env."""
        return tuple(self.training.evaluation.overrides) if self.training else ()

    @property
    def evaluation_seed(self) -> int:
        """Seed of the evaluation starts (the same for in-training and final evaluations)."""
        return self.training.evaluation.seed if self.training else 0

    def parameter(self, path: str) -> Any:
        """The configured value of `SECTION.NAME.PARAM`, e.g. the start of a curriculum."""
        section, key, param = split_parameter_path(path)
        name, params = self.configured(section, key)
        if param not in type(params).model_fields:
            raise ExperimentError(f"{name} has no such parameter", key=path, given=param,
                                  allowed=", ".join(type(params).model_fields))
        return getattr(params, param)

    def configured(self, section: str, key: str) -> tuple[str, Params]:
        """The plugin name and checked parameters of the component `key` of `section`."""
        found = {c.key: c for c in self.section(section)}
        if key not in found:
            raise ExperimentError(f"no {section} entry of this name", key=f"env.{section}.{key}", given=key,
                                  allowed=", ".join(found) or "none")
        return found[key].plugin.name, found[key].params

    def error(self, loc: Sequence, problem: str, **details: Any) -> ExperimentError:
        """An error about key path `loc`, naming the file (or override) that set it."""
        return ExperimentError(problem, file=origin_of(self.origins, tuple(loc)), key=key_path(loc), **details)

    def value_at(self, loc: Sequence) -> Any:
        """The resolved value at key path `loc`; None where there is none (a default)."""
        value: Any = self.data
        for part in loc:
            try:
                value = value[part]
            except (KeyError, IndexError, TypeError):
                return None
        return _plain(value)

    def parameter_error(self, component: "Component", exc: ParameterError, during: str) -> ExperimentError:
        """A plugin's `ParameterError` while it is built, values as this file gives them."""
        return parameter_error(exc, component.path, component.plugin.name, during, self.origins,
                               lambda loc: self.value_at(loc))

    def to_plain(self) -> dict[str, Any]:
        """The resolved experiment as plain dicts and lists (what `read_experiment` accepts)."""
        return _plain(self.data)

    def to_yaml(self) -> str:
        """The resolved experiment as one self-contained YAML document."""
        return self.to_yaml_data(self.to_plain())

    @staticmethod
    def to_yaml_data(data: Mapping[str, Any]) -> str:
        return yaml.safe_dump(_plain(data), sort_keys=False)


def resolved_data(data: Mapping[str, Any], overrides: Sequence[str], origins: Origins | None = None
                  ) -> tuple[dict, Origins]:
    """Resolved content plus overrides; `origins` (where each key came from) default to a placeholder."""
    plain = _plain(data)
    placeholder = f"<resolved experiment {plain.get('name', '')}>"
    origins = dict(origins) if origins else {p: placeholder for p in leaf_paths(plain)}
    for text in overrides:
        plain, origins = apply_override(plain, origins, text)
    return plain, origins


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _validation_error(exc: ValidationError, prefix: tuple, origins: Origins, model: type | None = None) -> ExperimentError:
    first = exc.errors()[0]
    loc = (*prefix, *first["loc"])
    details: dict[str, Any] = {}
    if first["type"] != "missing":
        details["given"] = first.get("input")
    if first["type"] == "extra_forbidden" and model is not None:
        section = _model_at(model, tuple(first["loc"][:-1])) or model  # the mapping the unknown key sits in
        plugin_level = prefix[:1] == ("env",) and section is model  # a component's own keys: `plugin` too
        details["allowed"] = "keys " + ", ".join((["plugin"] if plugin_level else []) + list(section.model_fields))
    more = len(exc.errors()) - 1
    problem = first["msg"] + (f" (and {more} more problem{'s' if more > 1 else ''})" if more else "")
    return ExperimentError(problem, file=origin_of(origins, loc), key=key_path(loc), **details)


def _model_at(model: type, loc: tuple) -> type | None:
    """The pydantic model of the mapping at key path `loc` inside `model` (through optional
    fields, lists and dicts of models), or None."""
    keyed = False  # the last field was a dict: the next part is one of its keys
    for part in loc:
        if keyed or isinstance(part, int):  # a dict's key or a list's index: the item's model is known
            keyed = False
            continue
        field_info = getattr(model, "model_fields", {}).get(part)
        if field_info is None:
            return None
        keyed = get_origin(field_info.annotation) is dict or any(
            get_origin(a) is dict for a in get_args(field_info.annotation))
        model = _unwrapped(field_info.annotation)
        if model is None:
            return None
    return model if hasattr(model, "model_fields") else None


def _unwrapped(annotation: Any) -> type | None:
    """The model class inside `X | None`, `list[X]` or `dict[str, X]`; None if there is none."""
    if hasattr(annotation, "model_fields"):
        return annotation
    for arg in reversed(get_args(annotation)):  # dict[str, X]: the value type comes last
        found = _unwrapped(arg)
        if found is not None:
            return found
    return None


def _component(section: str, key: str, raw: Any, registry: Registry, origins: Origins) -> Component:
    loc = ("env", section) if section == "simulator" else ("env", section, key)
    file = origin_of(origins, loc)
    kind = "simulator" if section == "simulator" else SECTION_KINDS[section]
    if section != "simulator" and not (isinstance(key, str) and re.fullmatch(IDENTIFIER, key)):
        raise ExperimentError("component names must be identifiers", file=file, key=key_path(loc), given=key,
                              allowed="letters, digits and _, not starting with a digit")
    if section == "rewards" and key.startswith("_"):
        raise ExperimentError("a reward's key names its term in info['reward_terms'], where gymnasium's vector "
                              "layout puts a mask named '_' + key beside each term", file=file, key=key_path(loc),
                              given=key, allowed="an identifier not starting with _")
    if section in SOURCE_SECTIONS and key in RESERVED_SOURCES:
        raise ExperimentError("this name is reserved for a built-in signal source", file=file, key=key_path(loc),
                              given=key, allowed=f"any identifier but {', '.join(RESERVED_SOURCES)}")
    if not isinstance(raw, dict) or "plugin" not in raw:
        raise ExperimentError(f"a {kind} needs 'plugin: NAME'", file=file, key=key_path((*loc, "plugin")),
                              given=raw, allowed=", ".join(registry.names(kind)))
    params = dict(raw)
    name = params.pop("plugin")
    try:
        plugin = registry.get(kind, name, key=key_path((*loc, "plugin")))
    except ExperimentError as exc:
        raise exc.located(origin_of(origins, (*loc, "plugin"))) from None
    try:
        checked = plugin.Params.model_validate(params)
    except ValidationError as exc:
        raise _validation_error(exc, loc, origins, plugin.Params) from None
    return Component(section, key, plugin, checked)


Source = str | Path | Sequence[str | Path] | Mapping[str, Any]


def read_experiment(paths: Source, overrides: Sequence[str] = (), origins: Origins | None = None) -> Experiment:
    """Read one experiment file (or several, later ones overriding) plus `KEY=VALUE` overrides,
    and check the file's shape and every plugin's parameters (references between plugins are
    checked by `corl_inspect.load.load_experiment`). `paths` may also be the resolved content
    of an experiment (`Experiment.data`, with its `origins` if known, so errors still name the
    file), e.g. on a remote worker without the files."""
    if isinstance(paths, Mapping):
        data, origins = resolved_data(paths, overrides, origins)
    else:
        path_list = [paths] if isinstance(paths, (str, Path)) else list(paths)
        data, origins = load_yaml(path_list, list(overrides))
    try:
        spec = ExperimentSpec.model_validate(data)
    except ValidationError as exc:
        raise _validation_error(exc, (), origins, ExperimentSpec) from None
    try:
        registry = Registry.from_modules(spec.plugins)
    except ExperimentError as exc:
        raise exc.located(origin_of(origins, ("plugins",))) from None
    env = spec.env
    components: dict[str, tuple[Component, ...]] = {
        "simulator": (_component("simulator", "simulator", env.simulator, registry, origins),)
    }
    for section in SECTION_KINDS:
        entries = getattr(env, section)
        components[section] = tuple(_component(section, k, v, registry, origins) for k, v in entries.items())
    _check_unique_sources(components, origins)
    info, metrics = dict(env.info), dict(spec.metrics)
    _check_reserved(info, RESERVED_INFO, ("env", "info"), "the env writes this info key itself", origins)
    _check_reserved(metrics, RESERVED_METRICS, ("metrics",), "every episode row has a column of this name", origins)
    terms = {reward_term_info(c.key) for c in components["rewards"]}
    for name, metric in metrics.items():
        if metric.info not in info and metric.info not in terms:
            raise ExperimentError("a metric reads an info key that env.info does not define, nor a reward term",
                                  file=origin_of(origins, ("metrics", name, "info")), key=f"metrics.{name}.info",
                                  given=metric.info, allowed=", ".join([*info, *sorted(terms)]) or "none")
    for component in components["filters"]:
        _add_filter_logs(component, info, metrics, origins)
    term_metrics = _reward_term_logs(components["rewards"], metrics, spec.metrics, origins)
    return Experiment(spec.name, data, origins, registry, components, info, metrics, term_metrics,
                      env.check_outputs, spec.algorithm, spec.training, spec.report)


def _check_unique_sources(components: Mapping[str, tuple[Component, ...]], origins: Origins) -> None:
    """Actuator, filter and sensor keys name signal sources: one key, one source."""
    seen: dict[str, str] = {}
    for section in SOURCE_SECTIONS:
        for c in components[section]:
            if c.key in seen:
                raise ExperimentError("two components name the same signal source", file=origin_of(origins, (
                    "env", section, c.key)), key=c.path, given=c.key, allowed=f"a key other than those of {seen[c.key]}")
            seen[c.key] = c.path


def _check_reserved(table: Mapping[str, Any], reserved: Sequence[str], where: tuple, problem: str,
                    origins: Origins) -> None:
    for name in table:
        if name in reserved or name.startswith("_"):
            raise ExperimentError(problem, file=origin_of(origins, (*where, name)), key=key_path((*where, name)),
                                  given=name, allowed=f"a name not starting with _ and other than {', '.join(reserved)}")


def _reward_term_logs(rewards: tuple[Component, ...], metrics: Mapping[str, MetricSpec], own: Mapping[str, Any],
                      origins: Origins) -> dict[str, MetricSpec]:
    """Every reward term's per-episode sum, as the metric `reward_<key>` (`own`: the file's
    metrics, `metrics` with the filters' added)."""
    out = {}
    for c in rewards:
        name = reward_term_metric(c.key)
        if name in metrics:  # blame the file's metric of that name, else the reward (a filter's metric clashes)
            loc = ("metrics", name) if name in own else ("env", "rewards", c.key)
            raise ExperimentError(f"the reward term {c.key!r} is summed per episode as {name!r}, a name already "
                                  "taken" + ("" if name in own else " by a filter's metric"),
                                  file=origin_of(origins, loc), key=key_path(loc), given=name,
                                  allowed="another metric name or reward key")
        out[name] = MetricSpec(info=reward_term_info(c.key), reduce="sum", label=f"reward: {c.key}")
    return out


def _add_filter_logs(component: Component, info: dict[str, str], metrics: dict[str, MetricSpec],
                     origins: Origins) -> None:
    """Every filter's interventions and corrections, in each step's info and as episode metrics."""
    key = component.key
    label = component.plugin.correction_label
    added_info = {f"{key}_intervened": f"{key}.intervened", f"{key}_correction": f"{key}.correction"}
    added_metrics = {
        f"{key}_interventions": MetricSpec(info=f"{key}_intervened", reduce="sum", label=f"{key}: interventions"),
        f"{key}_correction": MetricSpec(info=f"{key}_correction", reduce="sum", label=f"{key}: {label}"),
    }
    for names, table, where in ((added_info, info, "env.info"), (added_metrics, metrics, "metrics")):
        clash = [n for n in names if n in table]
        if clash:
            raise ExperimentError(f"the filter {key!r} logs under these names itself", file=origin_of(
                origins, (*where.split("."), clash[0])), key=f"{where}.{clash[0]}", given=clash[0],
                allowed=f"a name other than {', '.join(names)}")
        table.update(names)
