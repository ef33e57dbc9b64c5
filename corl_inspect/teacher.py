"""What a safety filter teaches the policy (`algorithm.imitation`, docs/training.md).

Each step, per copy: the action whose controls are those the filter would pass on when guarding
(its `allowed_<control>` outputs, mapped back through the actuators' `action_for`), and whether
they differ from the controls the policy's own action gave. The trainer pulls the policy's mean
action toward that target on the steps where it differs; the env only reports both in `info`
(`imitation_target` (E, A) and `imitation_active` (E, A): the action's columns the filter would
change, on the copies where it would; the other actuators' columns are never taught).
"""
from __future__ import annotations

import numpy as np

from corl_inspect.errors import ExperimentError
from corl_inspect.plugin import Actuator, Filter
from corl_inspect.schema import IMITATION_ACTIVE as ACTIVE, IMITATION_TARGET as TARGET  # info keys


class Teacher:
    """The imitation target of filter `key` for `num_envs` copies (see the module docstring)."""

    def __init__(self, key: str, controls: tuple[str, ...], actuators: list, action_splits, num_envs: int,
                 action_dim: int) -> None:
        self.key = key
        # (actuator, its action columns, the controls of it the filter guards), for those it guards
        self._taught = [(a, columns, [c for c in a.plugin.control_spaces() if c in controls])
                        for a, columns in zip(actuators, np.split(np.arange(action_dim), action_splits))
                        if set(a.plugin.control_spaces()) & set(controls)]
        self.target = np.zeros((num_envs, action_dim), np.float32)
        self.active = np.zeros((num_envs, action_dim), dtype=bool)

    def idle(self) -> None:
        """Nothing taught (a reset, where nothing steps)."""
        self.target = np.zeros_like(self.target)
        self.active = np.zeros_like(self.active)

    def observe(self, actions: np.ndarray, signals: dict) -> None:
        """After the filter ran on this step's `actions` (E, A); `signals` holds each actuator's
        controls (what the policy asked for) and the filter's outputs."""
        allowed_out = signals[self.key]
        target = np.array(actions, dtype=np.float32)
        active = np.zeros(target.shape, dtype=bool)
        for a, columns, taught in self._taught:
            desired = signals[a.key]
            allowed = {c: allowed_out[Filter.ALLOWED_PREFIX + c] if c in taught else v for c, v in desired.items()}
            target[:, columns] = a.plugin.action_for(allowed)
            changed = np.zeros(len(target), dtype=bool)
            for c in taught:
                changed |= (allowed[c] != desired[c]).reshape(len(target), -1).any(axis=1)
            active[:, columns] = changed[:, None]
        self.target, self.active = target, active


def build_teacher(experiment, key: str, sections: dict, signal_spaces: dict, action_splits, num_envs: int,
                  action_dim: int) -> Teacher:
    """The teacher of filter `key`, checked: a filter of the experiment that outputs
    `allowed_<control>` (in the control's space) for each control it filters, no other filter
    guarding the same controls (the teacher compares with the actuators' command), each control
    provided by an actuator whose `action_for` gives its actions; otherwise an ExperimentError
    naming the file and key `algorithm.imitation.filter`."""
    def error(message: str, allowed: str) -> ExperimentError:
        return experiment.error(["algorithm", "imitation", "filter"], message, given=key, allowed=allowed)

    filters = {f.key: f.plugin for f in sections["filters"]}
    if key not in filters:
        raise error(f"no filter {key!r} in env.filters", ", ".join(filters) or "none (the experiment has no filter)")
    plugin = filters[key]
    missing = [c for c in plugin.filtered_controls() if Filter.ALLOWED_PREFIX + c not in signal_spaces[key]]
    if missing:
        raise error(f"filter {key!r} ({plugin.name}) does not say what it would allow "
                    f"({', '.join(Filter.ALLOWED_PREFIX + c for c in missing)}), so it cannot teach",
                    "a filter that outputs allowed_<control> for each control it filters")
    controls = {c: space for a in sections["actuators"] for c, space in a.plugin.control_spaces().items()}
    for c in plugin.filtered_controls():
        given = signal_spaces[key][Filter.ALLOWED_PREFIX + c].shape
        if given != controls[c].shape:
            raise error(f"filter {key!r} gives {Filter.ALLOWED_PREFIX + c} of shape {given}, its control {c} is "
                        f"{controls[c].shape}", "allowed_<control> in the control's shape")
    others = [f.key for f in sections["filters"] if f.key != key and set(f.plugin.filtered_controls())
              & set(plugin.filtered_controls())]
    if others:
        raise error(f"filters {others} guard the same controls as {key!r}: what it would allow is compared with "
                    f"the actuators' command, not with theirs", "a teaching filter that is the only one on its controls")
    for a in sections["actuators"]:
        if not set(a.plugin.control_spaces()) & set(plugin.filtered_controls()):
            continue
        if type(a.plugin).action_for is Actuator.action_for:
            raise error(f"actuator {a.key!r} ({a.plugin.name}) has no action_for, the inverse of its act, so the "
                        f"filter's controls cannot be turned into actions", "actuators with action_for")
        zeros = {c: np.zeros((num_envs, *s.shape), s.dtype) for c, s in a.plugin.control_spaces().items()}
        shape, wanted = np.shape(a.plugin.action_for(zeros)), (num_envs, *a.plugin.action_space().shape)
        if shape != wanted:
            raise error(f"actuator {a.key!r} ({a.plugin.name}): action_for gives shape {shape}, its actions are "
                        f"{wanted}", "action_for returning (E, k) actions")
    return Teacher(key, tuple(plugin.filtered_controls()), list(sections["actuators"]), action_splits, num_envs,
                   action_dim)
