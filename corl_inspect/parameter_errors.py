"""A plugin's `ParameterError` as the one `ExperimentError` that names the key, the file that set
it and each parameter the problem weighs (with its value and file).

One formatter for both times a plugin may raise it: while it is built (values read from the
experiment file) and while it runs (values the plugins hold now, after any run-time change such
as a curriculum's `set_parameter`). The caller says which by the `value_of` it passes.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

from corl_inspect.errors import ExperimentError, key_path
from corl_inspect.plugin import ParameterError
from corl_inspect.yaml_loader import origin_of


def parameter_loc(component_path: str, param: str) -> tuple[str, ...]:
    """The key path of `param`: another component's full path ('env.dones.crash.buffer') as it
    stands, else the parameter of the component at `component_path` ('env.filters.rta')."""
    return tuple(param.split(".")) if param.startswith("env.") else (*component_path.split("."), *param.split("."))


def parameter_error(exc: ParameterError, component_path: str, plugin_name: str, during: str,
                    origins: Mapping[tuple, str], value_of: Callable[[tuple], Any],
                    component_file: str | None = None) -> ExperimentError:
    """`exc`, raised by the plugin `plugin_name` at `component_path` `during` ('cannot be built',
    'while running'), as an ExperimentError: the file is the one that set the key (else
    `component_file`, the file that configured the component); `value_of(loc)` gives a key's
    value (None where unknown) for the given value and for each weighed parameter."""
    def file_of(loc: tuple) -> str | None:
        return origin_of(origins, loc) or component_file

    def weighed(param: str) -> str:
        loc = parameter_loc(component_path, param)
        value = value_of(loc)
        return f"{key_path(loc)}{'' if value is None else f' = {value!r}'} ({file_of(loc)})"

    loc = parameter_loc(component_path, exc.param)
    problem = f"{plugin_name} {during}: {exc.problem}"
    if exc.weighs:
        problem += "; it weighs " + ", ".join(weighed(w) for w in exc.weighs)
    given = exc.given if exc.given is not None else value_of(loc)
    return ExperimentError(problem, file=file_of(loc), key=key_path(loc),
                           **({"given": given} if given is not None else {}), allowed=exc.allowed)
