"""Turn a validated `Experiment` into a running `Pipeline` of plugin instances.

Plugins are built in running order (the simulator, then `SECTION_KINDS`). Before each one is
built, what it reads is checked: its signal references (`Plugin.inputs`) against the signals
built before it, and its `simulator_interface` against the simulator. A typo, a sensor listed
too late or a plugin on the wrong simulator is one clear error naming the key in the file.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Component, Experiment
from corl_inspect.pipeline import KeyedPlugin, Pipeline
from corl_inspect.plugin import FILTER_FIELDS, BuildContext, ParameterError, Plugin, missing_members
from corl_inspect.schema import SECTION_KINDS
from corl_inspect.teacher import build_teacher
from corl_inspect.yaml_loader import origin_of

STEP_SPACE = spaces.Box(0, np.iinfo(np.int64).max, (), np.int64)  # signals["episode"]["step"]
FLAG_SPACE = spaces.Box(0, 1, (), np.bool_)  # each of signals["dones"]


def _build(component: Component, context: BuildContext, experiment: Experiment) -> Plugin:
    try:
        return component.plugin(component.params, context)
    except ParameterError as exc:
        raise experiment.parameter_error(component, exc, "cannot be built") from None
    except (ValueError, TypeError) as exc:
        if isinstance(exc, ExperimentError):
            raise
        raise experiment.error(component.path.split("."), f"{component.plugin.name} cannot be built: {exc}") from None


def _check_signal(ref: str, loc: list, context: BuildContext, experiment: Experiment) -> tuple[str, str]:
    known = context.signal_spaces
    source, _, field = ref.partition(".")
    if source not in known:
        raise experiment.error(loc, "unknown signal source (sources must be built before they are read)",
                               given=ref, allowed=", ".join(known))
    if field not in known[source]:
        raise experiment.error(loc, f"{source!r} has no field {field!r}", given=ref,
                               allowed=", ".join(f"{source}.{f}" for f in known[source]))
    return source, field


def _check_reads(component: Component, context: BuildContext, experiment: Experiment) -> None:
    """What the component's plugin reads exists: its signals, and what it needs of the simulator."""
    interface = component.plugin.simulator_interface
    if interface is not None:
        lacking = missing_members(context.simulator, interface)
        if lacking:
            raise experiment.error(
                [*component.path.split("."), "plugin"],
                f"{component.plugin.name} needs a simulator with {interface.__name__}'s attributes; "
                f"{context.simulator.name!r} lacks {', '.join(lacking)}",
                given=component.plugin.name, allowed=f"a simulator providing {interface.__name__}")
    for param, ref in component.plugin.inputs(component.params).items():
        _check_signal(ref, [*component.path.split("."), param], context, experiment)


def _boxes(declared: dict, component: Component, experiment: Experiment) -> dict[str, spaces.Box]:
    """A plugin's declared fields: each a gymnasium Box (signals are arrays of numbers)."""
    for field, space in declared.items():
        if not isinstance(space, spaces.Box):
            raise experiment.error([*component.path.split("."), "plugin"],
                                   f"{component.plugin.name} declares {field!r} as {type(space).__name__}",
                                   allowed="gymnasium.spaces.Box for every field (a flag: Box(0, 1, shape, bool))")
    return declared


def _filter_spaces(plugin, component: Component, context: BuildContext, experiment: Experiment):
    """A filter guards controls that actuators provide, and publishes them with its two fields."""
    provided = {name: (source, space) for source in (c.key for c in experiment.section("actuators"))
                for name, space in context.signal_spaces[source].items()}
    outputs = plugin.output_spaces()
    for name in plugin.filtered_controls():
        if name not in provided:
            raise experiment.error([*component.path.split("."), "plugin"],
                                   f"{plugin.name} filters the control {name!r}, which no actuator provides",
                                   given=name, allowed=", ".join(provided) or "none")
    missing = [f for f in (*plugin.filtered_controls(), *FILTER_FIELDS) if f not in outputs]
    if missing:
        raise experiment.error(component.path.split("."), f"{plugin.name} does not output {', '.join(missing)}",
                               allowed="its filtered controls, " + " and ".join(FILTER_FIELDS))
    return outputs


def assemble(experiment: Experiment, num_envs: int, info_level: str = "full", teacher: str | None = None,
             info_layout: str = "vector") -> Pipeline:
    """Build every plugin for `num_envs` copies and wire them into a pipeline; `teacher`: the key
    of a filter whose imitation target goes into every step's info (`corl_inspect.teacher`);
    `info_layout`: gymnasium's vector layout, or "copy" (one copy, as a single env gives it)."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be at least 1, got {num_envs}")
    context = BuildContext(num_envs=num_envs, configured=experiment.configured)
    simulator = _build(experiment.simulator, context, experiment)
    context.simulator = simulator
    context.signal_spaces["sim"] = simulator.state_spaces()
    context.signal_spaces["episode"] = {"step": STEP_SPACE}

    sections: dict[str, list[KeyedPlugin]] = {}
    built_from: dict[str, str] = {}  # 'dones.crash' -> 'filters.rta': a component whose parameters another was built from
    for section in SECTION_KINDS:
        sections[section] = []
        for component in experiment.section(section):
            _check_reads(component, context, experiment)
            context.configured = _recording(experiment, component.path.removeprefix("env."), built_from)
            plugin = _build(component, context, experiment)
            if section == "actuators":
                context.signal_spaces[component.key] = _boxes(plugin.control_spaces(), component, experiment)
            elif section == "filters":
                context.signal_spaces[component.key] = _filter_spaces(plugin, component, context, experiment)
            elif section == "sensors":
                context.signal_spaces[component.key] = _boxes(plugin.output_spaces(), component, experiment)
            elif section == "observation":
                _boxes({"space()": plugin.space()}, component, experiment)
            sections[section].append(KeyedPlugin(component.key, plugin))
        if section == "dones":
            context.signal_spaces["dones"] = {d.key: FLAG_SPACE for d in sections["dones"]}

    provided = {k for a in sections["actuators"] for k in a.plugin.control_spaces()}
    missing = [k for k in simulator.control_spaces() if k not in provided]
    if missing:
        raise experiment.error(["env", "actuators"], f"the simulator needs controls no actuator provides: {missing}",
                               allowed=", ".join(sorted(provided)) or "none")
    info = {name: _check_signal(ref, ["env", "info", name], context, experiment) for name, ref in experiment.info.items()}
    _check_metrics(experiment, info, context)
    files = {c.path.removeprefix("env."): origin_of(experiment.origins, (*c.path.split("."), "plugin"))
             for section in ("simulator", *SECTION_KINDS) for c in experiment.section(section)}  # who chose the plugin
    pipeline = Pipeline(num_envs, simulator, sections, info, experiment.episode_metrics, context.signal_spaces,
                        info_level, experiment.check_outputs, files, built_from, experiment.origins, info_layout)
    if teacher is not None:
        pipeline.teacher = build_teacher(experiment, teacher, sections, context.signal_spaces, pipeline.action_splits,
                                         num_envs, pipeline.action_space.shape[0])
    return pipeline


def _check_metrics(experiment: Experiment, info: dict[str, tuple[str, str]], context: BuildContext) -> None:
    """Each metric reduces one number per copy and step: its info key's field is a scalar per copy."""
    scalar = [name for name, (source, field) in info.items() if context.signal_spaces[source][field].shape == ()]
    for name, metric in experiment.metrics.items():
        if metric.info in info:  # else a reward term: one number per copy
            source, field = info[metric.info]
            shape = context.signal_spaces[source][field].shape
            if shape != ():
                raise experiment.error(["metrics", name, "info"], f"a metric reduces one number per copy and step; "
                                       f"env.info {metric.info} ({source}.{field}) is {shape} per copy",
                                       given=metric.info, allowed=", ".join(scalar) + " or a reward term")


def _recording(experiment: Experiment, reader: str, built_from: dict[str, str]):
    """`BuildContext.configured` for the component `reader`, noting each component whose
    parameters it reads: those stay as built while the env runs (`Pipeline.set_parameter`)."""
    def configured(section: str, key: str):
        found = experiment.configured(section, key)
        built_from.setdefault(f"{section}.{key}", reader)
        return found
    return configured
