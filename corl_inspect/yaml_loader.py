"""Reading experiment files: safe YAML, `!include`, `extends:` and `KEY=VALUE` overrides.

- Files are read with `yaml.SafeLoader`: tags that build Python objects are refused.
- `!include PATH` puts the content of another YAML file at that node.
- A top-level `extends: PATH` (or a list of paths) starts from those files, merged in order,
  and lays this file over them. Paths are relative to the file that names them.
- A key given twice in one mapping is an error, naming both lines.
- A later file or an override replaces values; mappings are merged key by key. Lists are
  replaced, except `plugins:`, which a child file (or a later file on the command line) adds to.
  A `plugins:` entry that is a file path (`*.py` or with a `/`) is relative to the file that lists
  it (to the working folder in `--set plugins=[...]`, which replaces the list). An override's
  value may come from a file: `KEY=@PATH` (relative to the working folder).
- `origins` remembers, for every key path, the file or override that gave it, so an error
  can name where a bad value came from.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from corl_inspect.errors import ExperimentError, key_path

Origins = dict[tuple, str]


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _yaml_error(exc: yaml.YAMLError, file: str) -> ExperimentError:
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    text = f"{context}; {problem}" if context else problem
    return ExperimentError(f"not valid YAML: {text}", file=file, key=where)


def _read(path: Path, stack: tuple[Path, ...]) -> tuple[Any, Origins]:
    path = path.resolve()
    if path in stack:
        chain = " -> ".join(_display(p) for p in (*stack, path))
        raise ExperimentError(f"include cycle: {chain}", file=_display(stack[-1]))
    text = _text_of(path, stack)
    stack = (*stack, path)
    file = _display(path)

    class Loader(yaml.SafeLoader):
        """A fresh SafeLoader per file, so `!include` knows which file it is in."""

    included: dict[int, tuple[Any, str, Origins]] = {}  # id of an included mapping or list -> it, its file, its origins

    def include(loader: yaml.SafeLoader, node: yaml.Node) -> Any:
        target = path.parent / str(loader.construct_scalar(node))
        data, sub_origins = _read(target, stack)
        if isinstance(data, (dict, list)):  # a scalar names the including file
            included[id(data)] = (data, _display(target.resolve()), sub_origins)
        return data

    Loader.add_constructor("!include", include)
    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping(file))
    try:
        data = yaml.load(text, Loader=Loader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, file) from None
    if data is None:
        raise ExperimentError("the file is empty (an experiment needs at least name: and env:)", file=file)
    if isinstance(data, dict) and "plugins" in data:
        data["plugins"] = _plugin_paths(data["plugins"], path.parent)
    origins = {p: file for p in leaf_paths(data)} | _included_origins(data, included)
    if isinstance(data, dict) and isinstance(data.get("plugins"), list):  # each entry's own file
        origins.update({("plugins", m): file for m in data["plugins"] if isinstance(m, str)})
    if isinstance(data, dict) and "extends" in data:
        bases = data.pop("extends")
        bases = [bases] if isinstance(bases, str) else bases
        if not isinstance(bases, list) or not all(isinstance(b, str) for b in bases):
            raise ExperimentError("extends must be a path or a list of paths", file=file, key="extends", given=bases)
        merged: Any = {}
        merged_origins: Origins = {}
        for base in bases:
            base_path = path.parent / base
            base_data, base_origins = _read(base_path, stack)
            if not isinstance(base_data, dict):
                raise ExperimentError("an extended file must hold a mapping", file=_display(base_path.resolve()),
                                      given=type(base_data).__name__, allowed=f"keys, as {file} has")
            merged, merged_origins = _merge_files(merged, base_data, merged_origins, base_origins)
        origins = {p: o for p, o in origins.items() if p[:1] != ("extends",)}
        data, origins = _merge_files(merged, data, merged_origins, origins)
    return data, origins


def _included_origins(data: Any, included: dict[int, tuple[Any, str, Origins]], prefix: tuple = ()) -> Origins:
    """The origins of what `!include` put into `data`: each key path inside an included file
    names that file (and a file it included in turn, its own), not the file that includes it."""
    found = included.get(id(data))
    if found is not None and found[0] is data:
        sub, file, sub_origins = found
        return {(*prefix, *p): o for p, o in sub_origins.items()} if isinstance(sub, dict) else {prefix: file}
    if isinstance(data, dict):
        return {p: o for k, v in data.items() for p, o in _included_origins(v, included, (*prefix, k)).items()}
    return {}


def _merge_files(base: dict, overlay: Any, base_origins: Origins, overlay_origins: Origins) -> tuple[Any, Origins]:
    """One file laid over another (an extended one, or an earlier one on the command line):
    `merge`, except that the overlay's `plugins:` adds to the base's list."""
    inherited = base.get("plugins") if isinstance(base, dict) else None
    data, origins = merge(base, overlay, base_origins, overlay_origins)
    if isinstance(inherited, list) and isinstance(data, dict) and isinstance(data.get("plugins"), list):
        data["plugins"] = [*inherited, *(m for m in data["plugins"] if m not in inherited)]
        # an entry keeps the file that listed it first (`check --list-modules` names it)
        origins.update({p: o for p, o in base_origins.items() if p[:1] == ("plugins",) and len(p) == 2})
    return data, origins


def _text_of(path: Path, stack: tuple[Path, ...]) -> str:
    """The file's text, or one error naming it: missing, a folder, not UTF-8 text."""
    named_by = _display(stack[-1]) if stack else None
    if path.is_dir():
        found = sorted(p.name for p in path.glob("*.yaml"))[:8]
        raise ExperimentError("this is a folder, not an experiment file", file=named_by, given=_display(path),
                              allowed="a YAML file" + (f", e.g. {', '.join(found)} in it" if found else ""))
    if not path.is_file():
        raise ExperimentError("file not found", file=named_by, given=_display(path))
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ExperimentError(f"not a text file: byte {exc.start} is not UTF-8", file=_display(path),
                              allowed="a YAML text file") from None


def _unique_mapping(file: str):
    """A mapping constructor that refuses a key given twice, naming both lines."""

    def construct(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict:
        seen: dict[Any, str] = {}
        for key_node, _ in node.value:  # the keys written here; those a `<<:` merge brings may be overridden
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = loader.construct_object(key_node, deep=True)
            mark = key_node.start_mark
            where = f"line {mark.line + 1}, column {mark.column + 1}"
            if key in seen:
                raise ExperimentError(f"the key {key!r} is given twice: at {seen[key]} and at {where}", file=file,
                                      key=where, allowed="each key once per mapping")
            seen[key] = where
        loader.flatten_mapping(node)
        return loader.construct_mapping(node, deep=True)

    return construct


def is_plugin_file(entry: str) -> bool:
    """A `plugins:` entry naming a Python file (a path), not a module."""
    return entry.endswith(".py") or "/" in entry


def _plugin_paths(entries: Any, folder: Path) -> Any:
    """`plugins:` with each file path made absolute, relative to the file that lists it, so the
    resolved experiment names the same files wherever it is read."""
    if not isinstance(entries, list):
        return entries
    return [str((folder / e).resolve()) if isinstance(e, str) and is_plugin_file(e) else e for e in entries]


def leaf_paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    if isinstance(data, dict) and data:
        return [p for k, v in data.items() for p in leaf_paths(v, (*prefix, k))]
    return [prefix]


def merge(base: Any, overlay: Any, base_origins: Origins, overlay_origins: Origins) -> tuple[Any, Origins]:
    """Overlay replaces base; two mappings merge key by key (new objects, inputs untouched)."""
    origins = dict(base_origins)

    def go(b: Any, o: Any, prefix: tuple) -> Any:
        if isinstance(b, dict) and isinstance(o, dict):
            out = dict(b)
            for k, v in o.items():
                out[k] = go(b[k], v, (*prefix, k)) if k in b else v
                if k not in b or not (isinstance(b[k], dict) and isinstance(v, dict)):
                    for p in [p for p in origins if p[: len(prefix) + 1] == (*prefix, k)]:
                        del origins[p]
            return out
        return o

    merged = go(base, overlay, ())
    origins.update(overlay_origins)
    return merged, origins


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """'env.rewards.delta_v.weight=0.01' -> (('env', 'rewards', 'delta_v', 'weight'), 0.01);
    'env.filters=@experiments/parts/rta.yaml' takes the value from that YAML file."""
    if "=" not in text:
        raise ExperimentError("an override must read KEY=VALUE", key="--set", given=text)
    key, raw = text.split("=", 1)
    parts = tuple(key.strip().split("."))
    if not all(parts):
        raise ExperimentError("an override key is a dotted path of names", key="--set", given=text)
    if raw.strip().startswith("@"):
        value, _ = _read(Path(raw.strip()[1:]), ())
        return parts, value
    if parts == ("plugins",):  # files in an override: relative to the working folder
        value = yaml.safe_load(raw) if raw.strip() else None
        return parts, _plugin_paths(value, Path.cwd())
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ExperimentError(f"override value is not valid YAML: {exc}", key=key, given=raw) from None
    return parts, value


def apply_override(data: dict, origins: Origins, text: str) -> tuple[dict, Origins]:
    """A copy of `data` with the value at the override's key path replaced."""
    parts, value = parse_override(text)
    overlay: Any = value
    for part in reversed(parts):
        overlay = {part: overlay}
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        node = node.get(part) if isinstance(node, dict) else None
        if node is not None and not isinstance(node, dict):
            raise ExperimentError(
                "override goes through a value that is not a mapping",
                key=key_path(parts[: i + 2]), given=text,
            )
    leaf_origins = {(*parts, *q): f"--set {text}" for q in leaf_paths(value)}
    return merge(data, overlay, origins, leaf_origins)


def load_yaml(paths: list[str | Path], overrides: list[str] = ()) -> tuple[dict, Origins]:
    """Read, merge in order and override; returns the data and where each key came from."""
    data: Any = {}
    origins: Origins = {}
    for p in paths:
        file_data, file_origins = _read(Path(p), ())
        if not isinstance(file_data, dict):
            raise ExperimentError("an experiment file must hold a mapping", file=_display(Path(p)), given=type(file_data).__name__)
        data, origins = _merge_files(data, file_data, origins, file_origins)
    for text in overrides:
        data, origins = apply_override(data, origins, text)
    return data, origins


def origin_of(origins: Origins, loc: tuple) -> str | None:
    """The file (or override) that gave key path `loc`; for a key that is absent (a missing
    key), the file that gave the nearest enclosing mapping."""
    for n in range(len(loc), 0, -1):
        if loc[:n] in origins:
            return origins[loc[:n]]
        below = [o for p, o in origins.items() if p[:n] == loc[:n]]
        if below:
            return below[-1]
    return None
