"""What a safety filter teaches the policy (`algorithm.imitation`, docs/training.md).

Each step, per copy: the action whose controls are those the filter would pass on when guarding
(its `allowed_<control>` outputs, mapped back through the actuators' `action_for`), and whether
they differ from the controls the policy's own action gave. The trainer pulls the policy's mean
action toward that target on the steps where it differs; the env only reports both in `info`
(`imitation_target` (E, A) and `imitation_active` (E,)).
"""
from __future__ import annotations

import numpy as np

from corl_inspect.errors import ExperimentError
from corl_inspect.plugin import Actuator, Filter

TARGET, ACTIVE = "imitation_target", "imitation_active"  # info keys


class Teacher:
    """The imitation target of filter `key` for `num_envs` copies (see the module docstring)."""

    def __init__(self, key: str, controls: tuple[str, ...], actuators: list, action_splits, num_envs: int,
                 action_dim: int) -> None:
        self.key, self.controls = key, controls
        self._actuators, self._splits = actuators, action_splits
        self.target = np.zeros((num_envs, action_dim), np.float32)
        self.active = np.zeros(num_envs, dtype=bool)

    def idle(self) -> None:
        """Nothing taught (a reset, where nothing steps)."""
        self.target = np.zeros_like(self.target)
        self.active = np.zeros_like(self.active)

    def observe(self, actions: np.ndarray, signals: dict) -> None:
        """After the filter ran on this step's `actions` (E, A); `signals` holds each actuator's
        controls (what the policy asked for) and the filter's outputs."""
        allowed_out = signals[self.key]
        target = np.array(actions, dtype=np.float32)
        active = np.zeros(len(target), dtype=bool)
        slices = np.split(np.arange(target.shape[1]), self._splits) if len(self._actuators) > 1 else [None]
        for a, columns in zip(self._actuators, slices):
            desired = signals[a.key]
            taught = [c for c in desired if c in self.controls]
            if not taught:
                continue
            allowed = {c: allowed_out[Filter.ALLOWED_PREFIX + c] if c in taught else v for c, v in desired.items()}
            if columns is None:
                target[:] = a.plugin.action_for(allowed)
            else:
                target[:, columns] = a.plugin.action_for(allowed)
            for c in taught:
                active |= (allowed[c] != desired[c]).reshape(len(target), -1).any(axis=1)
        self.target, self.active = target, active


def build_teacher(experiment, key: str, sections: dict, signal_spaces: dict, action_splits, num_envs: int,
                  action_dim: int) -> Teacher:
    """The teacher of filter `key`, checked: a filter of the experiment that outputs
    `allowed_<control>` for each control it filters, each provided by an actuator with `action_for`;
    otherwise an ExperimentError naming the file and key `algorithm.imitation.filter`."""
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
    for a in sections["actuators"]:
        if set(a.plugin.control_spaces()) & set(plugin.filtered_controls()) and \
                type(a.plugin).action_for is Actuator.action_for:
            raise error(f"actuator {a.key!r} ({a.plugin.name}) has no action_for, the inverse of its act, so the "
                        f"filter's controls cannot be turned into actions", "actuators with action_for")
    return Teacher(key, tuple(plugin.filtered_controls()), list(sections["actuators"]), action_splits, num_envs,
                   action_dim)

