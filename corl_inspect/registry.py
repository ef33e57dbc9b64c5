"""Which plugin classes an experiment may name: built from explicit module lists, never global.

A plugin module lists its classes in a module-level `PLUGINS` tuple. A registry is made from
the framework's built-ins, the modules named by installed packages' entry points (group
`corl_inspect.plugins`, each pointing at such a module) and the modules an experiment lists
under `plugins:` (importable names, or `.py` files, made absolute by the loader). Two different classes under one kind and name are an error, never a guess.
"""
from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import inspect
import sys
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from types import MappingProxyType, ModuleType
from typing import Iterable, Mapping

from corl_inspect.errors import ExperimentError
from corl_inspect.plugin import PLUGIN_KINDS, Params, Plugin
from corl_inspect.yaml_loader import is_plugin_file

ENTRY_POINT_GROUP = "corl_inspect.plugins"
FILE_MODULE_PREFIX = "corl_inspect_plugin_file_"  # the module names plugin files are imported under
BUILTIN_MODULES = ("corl_inspect.builtin_plugins",)


def _import_file(path: str) -> ModuleType:
    """A plugin module given as a file: imported once per process under a name made from its path
    (so two files of the same name do not collide); while it runs, its folder is on sys.path."""
    file = Path(path)
    name = FILE_MODULE_PREFIX + hashlib.sha1(str(file).encode()).hexdigest()[:12] + "_" + file.stem
    if name in sys.modules:
        return sys.modules[name]
    if not file.is_file():
        raise ExperimentError("plugin file not found", key="plugins", given=path,
                              allowed="a module name, or a .py file relative to the experiment file that lists it "
                              "(to the working folder in --set plugins=[...])")
    spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    sys.path.insert(0, str(file.parent))  # as for a script: modules beside it are importable from it
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    finally:
        sys.path.remove(str(file.parent))
    return module


def _source(plugin: type) -> str:
    """Where a plugin class comes from: its file for a plugin file, else its module."""
    module = sys.modules.get(plugin.__module__)
    file = getattr(module, "__file__", None)
    return f"{file}: {plugin.__name__}" if plugin.__module__.startswith(FILE_MODULE_PREFIX) and file else \
        f"{plugin.__module__}.{plugin.__name__}"


def _module_plugins(module_name: str) -> tuple[type[Plugin], ...]:
    as_file = is_plugin_file(module_name)
    try:
        module = _import_file(module_name) if as_file else importlib.import_module(module_name)
    except ExperimentError:
        raise
    except ModuleNotFoundError as exc:
        listed = not as_file and exc.name is not None and module_name.startswith(exc.name)
        hint = ("; a module outside the package must be on the import path (PYTHONPATH), or name its file: "
                "plugins: [path/to/module.py]") if listed else f"; the plugin module imports {exc.name!r}, which is " \
            "not installed (a module beside a plugin file is importable from it)"
        raise ExperimentError(f"cannot import plugin module: {exc}{hint}", key="plugins", given=module_name) from exc
    except Exception as exc:  # a syntax error or an exception raised while the module runs
        where = f" (line {exc.lineno})" if isinstance(exc, SyntaxError) and exc.lineno else ""
        raise ExperimentError(f"the plugin module failed to import: {type(exc).__name__}: {exc}{where}", key="plugins",
                              given=module_name) from exc
    found = getattr(module, "PLUGINS", None)
    if found is None:
        raise ExperimentError(
            "plugin module has no PLUGINS tuple", key="plugins", given=module_name,
            allowed="a module defining PLUGINS = (PluginClass, ...)",
        )
    return tuple(found)


def import_order(modules: Iterable[str], use_entry_points: bool = True) -> list[tuple[str, list[str]]]:
    """The modules a registry imports, in order, each once, with why: "built in", "entry point of
    <package>", or "plugins" (listed by the experiment)."""
    found: dict[str, list[str]] = {}
    for name in BUILTIN_MODULES:
        found.setdefault(name, []).append("built in")
    for ep in entry_points(group=ENTRY_POINT_GROUP) if use_entry_points else ():
        found.setdefault(ep.value, []).append(f"entry point of {ep.dist.name if ep.dist else 'an installed package'}")
    for name in modules:
        found.setdefault(name, []).append("plugins")
    return list(found.items())


@dataclass(frozen=True)
class Registry:
    """An immutable map `(kind, name) -> plugin class`."""

    classes: Mapping[tuple[str, str], type[Plugin]]

    @classmethod
    def from_modules(cls, modules: Iterable[str], use_entry_points: bool = True) -> "Registry":
        classes: dict[tuple[str, str], type[Plugin]] = {}
        for module_name, _ in import_order(modules, use_entry_points):
            for plugin in _module_plugins(module_name):
                if not (isinstance(plugin, type) and issubclass(plugin, PLUGIN_KINDS) and plugin.name):
                    raise ExperimentError(
                        "PLUGINS holds something that is not a named plugin class",
                        key="plugins", given=f"{module_name}: {plugin!r}",
                    )
                if inspect.isabstract(plugin):
                    missing = ", ".join(sorted(plugin.__abstractmethods__))
                    base = next(k for k in PLUGIN_KINDS if issubclass(plugin, k)).__name__
                    raise ExperimentError(
                        f"{plugin.kind} plugin {plugin.name!r} does not implement {missing}",
                        key="plugins", given=f"{module_name}.{plugin.__name__}",
                        allowed=f"a class defining every method of corl_inspect.plugin.{base}",
                    )
                if not (isinstance(plugin.Params, type) and issubclass(plugin.Params, Params)):
                    raise ExperimentError(
                        f"{plugin.kind} plugin {plugin.name!r}: its Params does not derive from corl_inspect.plugin.Params",
                        key="plugins", given=f"{_source(plugin)}: {plugin.Params!r}",
                        allowed="class MyParams(corl_inspect.plugin.Params): unknown keys are then refused, values frozen",
                    )
                key = (plugin.kind, plugin.name)
                if key in classes and classes[key] is not plugin:
                    raise ExperimentError(
                        f"two {plugin.kind} plugins are named {plugin.name!r}",
                        key="plugins", given=f"{_source(classes[key])} and {_source(plugin)}",
                    )
                classes[key] = plugin
        return cls(MappingProxyType(classes))

    def __reduce__(self):
        # pickled as its plain map (a mappingproxy does not pickle), the classes by reference: an
        # env in a checkpoint's sampling state holds its experiment, and so this
        return (_registry_of, (dict(self.classes),))

    def names(self, kind: str) -> list[str]:
        return sorted(name for k, name in self.classes if k == kind)

    def get(self, kind: str, name: str, key: str | None = None) -> type[Plugin]:
        """The class, or an error listing the known names of that kind and the closest one."""
        try:
            return self.classes[(kind, name)]
        except KeyError:
            known = self.names(kind)
            close = difflib.get_close_matches(str(name), known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ExperimentError(
                f"unknown {kind} plugin{hint}", key=key, given=name, allowed=", ".join(known) or "none registered"
            ) from None


def _registry_of(classes: dict[tuple[str, str], type[Plugin]]) -> Registry:
    """A `Registry` again from its pickled map."""
    return Registry(MappingProxyType(classes))
