"""The plugins' parameters while an environment runs: a tunable one read and set by its path
('rewards.delta_v.weight', what a curriculum drives), and a plugin's `ParameterError` turned
into the one `ExperimentError` that names the file, the key and the values the plugins hold now."""
from __future__ import annotations

from typing import Any, Mapping

from pydantic import ValidationError

from corl_inspect.errors import ExperimentError
from corl_inspect.parameter_errors import parameter_error
from corl_inspect.plugin import ParameterError, Plugin
from corl_inspect.schema import split_parameter_path


class RunParameters:
    """The parameters of an assembled environment's plugins. `by_path`: 'SECTION.KEY' -> plugin;
    `files`: 'sensors.camera' -> the experiment file that configured it; `built_from`:
    'dones.crash' -> 'filters.rta', a component whose parameters another read when it was built;
    `origins`: where each key of the experiment came from."""

    def __init__(self, simulator: Plugin, sections: Mapping[str, list], by_path: Mapping[str, Plugin],
                 files: Mapping[str, str | None] | None = None, built_from: Mapping[str, str] | None = None,
                 origins: Mapping[tuple, str] | None = None) -> None:
        self._simulator, self._sections, self._by_path = simulator, sections, by_path
        self._files, self._built_from, self._origins = dict(files or {}), dict(built_from or {}), dict(origins or {})

    def error(self, where: str, plugin: Plugin, exc: ParameterError) -> ExperimentError:
        """A plugin's `ParameterError` while it runs (`where`: 'sensors.camera'), with the values
        the plugins hold now."""
        return parameter_error(exc, f"env.{where}", plugin.name, "while running", self._origins,
                               self._value_now, component_file=self._files.get(where))

    def _value_now(self, loc: tuple) -> Any:
        """The value a plugin holds now for the parameter at key path `loc`
        ('env', SECTION, NAME, PARAM, ... or 'env', 'simulator', PARAM, ...); None where there is none."""
        if loc[:1] != ("env",) or len(loc) < 3:
            return None
        if loc[1] == "simulator":
            plugin, params = self._simulator, loc[2:]
        else:
            plugin, params = self._by_path.get(".".join(loc[1:3])), loc[3:]
        if plugin is None or not params:
            return None
        value: Any = plugin.params
        for part in params:
            value = value.get(part) if isinstance(value, Mapping) else getattr(value, part, None)
        return value

    def _find(self, path: str) -> tuple[Plugin, str, str]:
        section, key, param = split_parameter_path(path)
        plugin = self._by_path.get(f"{section}.{key}")
        if plugin is None:
            raise ExperimentError(f"no {section} entry of this name", key=path, given=key,
                                  allowed=", ".join(p.key for p in self._sections[section]))
        if param not in plugin.tunable:
            raise ExperimentError(f"{plugin.name} cannot change this parameter while running", key=path,
                                  given=param, allowed=", ".join(plugin.tunable) or "none")
        return plugin, param, f"env.{section}.{key}.{param}"

    def get(self, path: str) -> Any:
        """The value of the tunable parameter at 'SECTION.KEY.PARAM'."""
        plugin, param, _ = self._find(path)
        return getattr(plugin.params, param)

    def set(self, path: str, value: Any) -> None:
        """Set a tunable plugin parameter for all copies, checked by the plugin's model; not one
        of a component another plugin was built from (it read them once, when it was built)."""
        plugin, param, full = self._find(path)
        section, key, _ = split_parameter_path(path)
        reader = self._built_from.get(f"{section}.{key}")
        if reader is not None:
            raise ExperimentError(f"env.{reader} was built from env.{section}.{key}'s parameters (e.g. a filter's walls "
                                  f"from a done's radius), so they stay as built while the env runs", key=path,
                                  given=param, allowed="the value in the experiment file")
        try:
            plugin.params = type(plugin.params).model_validate({**plugin.params.model_dump(), param: value})
        except ValidationError as exc:
            raise ExperimentError(exc.errors()[0]["msg"], key=full, given=value) from None
