"""Turn a validated `Experiment` into a running `Pipeline` of plugin instances.

Plugins are built in running order; each one's signal references (`Plugin.inputs`) are
checked against the signals built before it, so a typo or a sensor listed too late is one
clear error naming the key in the experiment file.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Component, Experiment
from corl_inspect.pipeline import Named, Pipeline
from corl_inspect.plugin import BuildContext, Plugin


def _build(component: Component, context: BuildContext, experiment: Experiment) -> Plugin:
    try:
        return component.plugin(component.params, context)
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


def _check_inputs(plugin: Plugin, component: Component, context: BuildContext, experiment: Experiment) -> None:
    for param, ref in plugin.inputs().items():
        _check_signal(ref, [*component.path.split("."), param], context, experiment)


def assemble(experiment: Experiment, num_envs: int) -> Pipeline:
    """Build every plugin for `num_envs` copies and wire them into a pipeline."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be at least 1, got {num_envs}")
    context = BuildContext(num_envs=num_envs)
    sim_component = experiment.simulator
    simulator = _build(sim_component, context, experiment)
    context.simulator = simulator
    context.signal_spaces["sim"] = simulator.state_spaces()
    context.signal_spaces["episode"] = {"step": spaces.Box(0, np.iinfo(np.int64).max, (), np.int64)}

    built: dict[str, list[Named]] = {}
    for section in ("actuators", "sensors", "observation", "dones", "rewards"):
        built[section] = []
        for component in experiment.section(section):
            plugin = _build(component, context, experiment)
            _check_inputs(plugin, component, context, experiment)
            if section == "actuators":
                context.signal_spaces[component.key] = plugin.control_spaces()
            elif section == "sensors":
                context.signal_spaces[component.key] = plugin.output_spaces()
            built[section].append(Named(component.key, plugin))
        if section == "dones":
            flag = spaces.Box(0, 1, (), np.bool_)
            context.signal_spaces["dones"] = {n.key: flag for n in built["dones"]}

    provided = {k for a in built["actuators"] for k in a.plugin.control_spaces()}
    missing = [k for k in simulator.control_spaces() if k not in provided]
    if missing:
        raise experiment.error(["env", "actuators"], f"the simulator needs controls no actuator provides: {missing}",
                               allowed=", ".join(sorted(provided)) or "none")
    info = {name: _check_signal(ref, ["env", "info", name], context, experiment) for name, ref in experiment.info.items()}
    return Pipeline(num_envs, simulator, built["actuators"], built["sensors"], built["observation"],
                    built["dones"], built["rewards"], info, dict(experiment.metrics), context.signal_spaces)
