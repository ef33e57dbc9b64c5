"""What an experiment will import, found without importing anything.

An experiment's `plugins:` modules (and every installed package's `corl_inspect.plugins` entry
points) are imported when the experiment loads: they are code that runs. `experiment_modules`
lists them with the file each comes from, so that a file from elsewhere can be read before it
runs (`corl-inspect check --list-modules`; docs/security.md).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from corl_inspect.errors import ExperimentError
from corl_inspect.registry import import_order
from corl_inspect.yaml_loader import is_plugin_file, load_yaml, origin_of


@dataclass(frozen=True)
class ModuleSource:
    name: str  # dotted module name
    reason: str  # why: "built in", "entry point of <package>", "<file>: plugins", or several
    location: str | None  # the file that will run, if it can be found without importing

    def line(self) -> str:
        return f"{self.name}  ({self.reason}; {self.location or 'not found on the import path'})"


def _find_spec(fullname: str, search: list[str] | None):
    """Ask each import finder (the path finder, an editable install's finder, ...) without
    importing anything: finders only locate, the import system is what runs parents."""
    for finder in sys.meta_path:
        find = getattr(finder, "find_spec", None)
        if find is not None:
            spec = find(fullname, search)
            if spec is not None:
                return spec
    return None


def module_location(name: str) -> str | None:
    """The file a module would be loaded from, located component by component by the import
    finders alone, so that no package's `__init__` runs (already imported: its file)."""
    if is_plugin_file(name):  # a file path, made absolute by the loader
        return name if Path(name).is_file() else None
    if name in sys.modules:
        return getattr(sys.modules[name], "__file__", None) or "already imported"
    parts = name.split(".")
    search: list[str] | None = None  # None: sys.path, for the top-level package
    spec = None
    for i in range(len(parts)):
        spec = _find_spec(".".join(parts[: i + 1]), search)
        if spec is None:
            return None
        search = list(spec.submodule_search_locations or [])
    return spec.origin or (search[0] if search else None)  # a namespace package: its folder


def experiment_modules(paths: Sequence[str | Path], overrides: Sequence[str] = ()) -> list[ModuleSource]:
    """Every module that loading the experiment imports, in the registry's import order, none
    imported here."""
    data, origins = load_yaml(list(paths), list(overrides))
    listed = data.get("plugins", []) if isinstance(data, dict) else []
    if not isinstance(listed, list) or not all(isinstance(m, str) for m in listed):
        raise ExperimentError("plugins must be a list of module names or .py files", file=origin_of(origins, ("plugins",)),
                              key="plugins", given=listed, allowed="e.g. [plugins.inspection, my_plugins.py]")
    listing = origin_of(origins, ("plugins",)) or "the experiment"

    def why(name: str, reason: str) -> str:
        return f"{origins.get(('plugins', name), listing)}: plugins" if reason == "plugins" else reason

    return [ModuleSource(name, ", and ".join(why(name, r) for r in reasons), module_location(name))
            for name, reasons in import_order(listed)]
