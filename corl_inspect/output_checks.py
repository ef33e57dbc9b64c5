"""Plugin outputs checked against what the plugin declared, with the plugin named in the error.

`env.check_outputs` says when: `first` (default) checks each plugin's first output, `always`
every step (for debugging a plugin), `never` not at all. What is checked: a dict of fields holds
exactly the declared fields; each array has the shape (E, *declared shape), a numeric dtype, no
NaN and no value outside the declared bounds; a reward is (E,) float; a done is (E,) bool. A
non-finite reward, a non-finite observation and an observation part of the wrong shape are
refused every step whatever the setting (the `refuse_*` methods, called by the pipeline when its
own cheap test fails), since they would turn returns into NaN, or mix up copies, without a word.
"""
from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np
from gymnasium import spaces

from corl_inspect.errors import PluginOutputError

CHECK_OUTPUTS = ("first", "always", "never")


class OutputChecks:
    """Which outputs to check now: every plugin's first (`first`), all (`always`) or none."""

    def __init__(self, mode: str, num_envs: int, files: Mapping[str, str | None] | None = None,
                 expected: Iterable[str] = ()) -> None:
        if mode not in CHECK_OUTPUTS:
            raise ValueError(f"check_outputs must be one of {', '.join(CHECK_OUTPUTS)}, got {mode!r}")
        self.mode, self.num_envs = mode, num_envs
        self.files = dict(files or {})  # 'sensors.camera' -> the experiment file that configured it
        self._done: set[str] = set()
        self._unseen = set(expected)  # `first`: the places whose first output is still to come
        # whether any output may still be checked: callers skip the calls (and their names) once not
        self.pending = mode != "never"

    def due(self, where: str) -> bool:
        """Whether the output of the plugin at `where` ('sensors.camera') is checked this time."""
        if self.mode == "never" or (self.mode == "first" and where in self._done):
            return False
        self._done.add(where)
        if self._unseen:
            self._unseen.discard(where)
            self.pending = self.mode == "always" or bool(self._unseen)
        return True

    def fields(self, where: str, plugin: object, out: object, declared: Mapping[str, spaces.Box]) -> None:
        """A dict of (E, ...) arrays, one per declared field."""
        if not self.due(where):
            return
        name = self.named(where, plugin)
        if not isinstance(out, Mapping):
            raise PluginOutputError(f"{name} returned {type(out).__name__}, not a dict of its fields "
                                    f"({', '.join(declared)})")
        missing, extra = [f for f in declared if f not in out], [f for f in out if f not in declared]
        if missing or extra:
            raise PluginOutputError(f"{name} returned the fields {sorted(out)}; it declares {sorted(declared)}"
                                    + (f" (missing: {missing})" if missing else "")
                                    + (f" (undeclared: {extra})" if extra else ""))
        for field, space in declared.items():
            _check_array(f"{name}, field {field!r}", out[field], (self.num_envs, *space.shape), space)

    def array(self, where: str, plugin: object, out: object, space: spaces.Box) -> None:
        """One (E, *space.shape) array (an observation slice)."""
        if self.due(where):
            _check_array(self.named(where, plugin), out, (self.num_envs, *space.shape), space)

    def flags(self, where: str, plugin: object, out: object) -> None:
        """A done's (E,) booleans."""
        if not self.due(where):
            return
        value = np.asarray(out)
        if value.shape != (self.num_envs,) or value.dtype != bool:
            raise PluginOutputError(f"{self.named(where, plugin)} returned {_described(value)}; a done returns "
                                    f"({self.num_envs},) bool, one flag per copy")

    def values(self, where: str, plugin: object, out: object) -> None:
        """A reward's (E,) floats."""
        if not self.due(where):
            return
        value = np.asarray(out)
        if value.shape != (self.num_envs,) or value.dtype.kind not in "fiu":
            raise PluginOutputError(f"{self.named(where, plugin)} returned {_described(value)}; a reward returns "
                                    f"({self.num_envs},) floats, one per copy")


    def refuse_non_finite_reward(self, terms: Mapping[str, np.ndarray], plugins: Mapping[str, object]) -> None:
        """Called when the summed reward is not finite: names the first term that is not."""
        for key, value in terms.items():
            bad = np.flatnonzero(~np.isfinite(value))
            if bad.size:
                raise PluginOutputError(f"{self.named('rewards.' + key, plugins[key])} returned a non-finite "
                                        f"reward ({float(value[bad[0]])}) in copies {bad[:8].tolist()}")
        with np.errstate(over="ignore", invalid="ignore"):
            total = sum(terms.values())
        bad = np.flatnonzero(~np.isfinite(total))
        raise PluginOutputError(f"the reward terms {', '.join(f'env.rewards.{k}' for k in terms)} are finite but "
                                f"their sum overflows (to {float(total[bad[0]])}) in copies {bad[:8].tolist()}; "
                                f"each term must stay far below 1e308")

    def refuse_observation_shapes(self, parts: list, outputs: list, shapes: list[tuple[int, int]]) -> None:
        """Called when the observation parts' shapes are not their declared (E, width) `shapes`
        (`parts`: the keyed plugins): names the first that is not (never broadcast into every copy)."""
        for part, out, shape in zip(parts, outputs, shapes):
            if np.shape(out) != shape:
                raise PluginOutputError(f"{self.named('observation.' + part.key, part.plugin)} has shape "
                                        f"{np.shape(out)}; it declares ({shape[1]},) per copy, so "
                                        f"{shape} for {self.num_envs} copies")

    def refuse_non_finite_observation(self, parts: list, edges: np.ndarray, obs: np.ndarray) -> None:
        """Called when the float32 observation is not finite: names the part (its columns end at
        `edges`) of the first such column, and the copies."""
        bad_columns = np.flatnonzero(~np.isfinite(obs).all(axis=0))
        part = parts[int(np.searchsorted(edges, bad_columns[0], side="right"))]
        copies = np.flatnonzero(~np.isfinite(obs).all(axis=1))
        raise PluginOutputError(f"{self.named('observation.' + part.key, part.plugin)} is NaN or inf (as "
                                f"float32) in copies {copies[:8].tolist()}: the slice computed a non-finite value")

    def named(self, where: str, plugin: object) -> str:
        """'experiments/x.yaml: env.sensors.camera (plugin 'inspection_camera')'."""
        file = self.files.get(where)
        return (f"{file}: " if file else "") + f"env.{where} (plugin {getattr(plugin, 'name', type(plugin).__name__)!r})"


def _described(value: np.ndarray) -> str:
    return f"an array of shape {value.shape} and dtype {value.dtype}"


def _check_array(name: str, out: object, shape: tuple[int, ...], space: spaces.Box) -> None:
    value = np.asarray(out)
    if value.shape != shape:
        raise PluginOutputError(f"{name} has shape {value.shape}; it declares {space.shape} per copy, so {shape} "
                                f"for {shape[0]} copies")
    if value.dtype.kind not in "fiub":
        raise PluginOutputError(f"{name} has dtype {value.dtype}; a signal is numbers or booleans")
    if value.dtype.kind == "f" and np.isnan(value).any():
        copies = np.flatnonzero(np.isnan(value.reshape(shape[0], -1)).any(axis=1))
        raise PluginOutputError(f"{name} is NaN in copies {copies[:8].tolist()}")
    if value.dtype.kind != "b":
        low, high = np.broadcast_to(space.low, space.shape), np.broadcast_to(space.high, space.shape)
        outside = (value < low) | (value > high)
        if outside.any():
            at = np.argwhere(outside)[0]
            raise PluginOutputError(f"{name} is {value[tuple(at)].item()} in copy {at[0]}, outside its declared bounds "
                                    f"[{low[tuple(at[1:])]}, {high[tuple(at[1:])]}]")
