"""A grid of variants: every combination of the values of some settings, each a whole experiment.

`grid: {KEY: [V1, V2], ...}` in the experiment file (or `train --grid KEY=V1,V2`) names settings
as `--set` does; each combination is a variant, loaded and checked like an experiment with those
overrides, and trained for every seed. Variants are named from their values, readably, stably and
safely for a file system: `KEY_LAST_PART=VALUE` pairs joined by `,`.
"""
from __future__ import annotations

import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment
from corl_inspect.load import load_experiment

GRID_KEY = "grid"
GRID_FILE = "grid.json"  # at the top of a grid's run folder: the variants and their overrides


@dataclass(frozen=True)
class Variant:
    name: str  # its folder in the run folder
    overrides: tuple[str, ...]  # KEY=VALUE, in the grid's key order
    experiment: Experiment


def parse_grid_option(text: str) -> tuple[str, list[Any]]:
    """`KEY=V1,V2,...` (a value may be YAML, with commas inside brackets or braces)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise ExperimentError("a grid option is KEY=V1,V2,...", key="--grid", given=text,
                              allowed="e.g. --grid algorithm.lr=1e-4,3e-4")
    parts, depth, current = [], 0, ""
    for char in values:  # split at the commas outside brackets and braces
        if char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    try:
        return key.strip(), [_number(yaml.safe_load(p)) for p in parts]
    except yaml.YAMLError as exc:
        raise ExperimentError(f"a grid value is not YAML: {exc}", key="--grid", given=text) from None


def _number(value: Any) -> Any:
    """YAML 1.1 reads 1e-4 as text; a grid value that reads as a number is one."""
    if isinstance(value, str) and re.fullmatch(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+", value.strip()):
        return float(value)
    return value


def grid_of(experiment: Experiment, options: Sequence[str] = ()) -> dict[str, list[Any]]:
    """The grid: the file's `grid:` mapping, then each `--grid` option (which replaces a key's values)."""
    grid = {str(k): list(v) for k, v in (experiment.data.get(GRID_KEY) or {}).items()}
    for option in options:
        key, values = parse_grid_option(option)
        grid[key] = values
    for key, values in grid.items():
        if not values:
            raise ExperimentError("a grid key needs at least one value", key=f"{GRID_KEY}.{key}", given=values)
        if len({json.dumps(v, sort_keys=True) for v in values}) < len(values):
            raise ExperimentError("a grid key lists a value twice", key=f"{GRID_KEY}.{key}", given=values)
    return grid


def variant_name(assignment: Sequence[tuple[str, Any]]) -> str:
    """`lr=0.0003,deadband=0.05`: the last part of each key and its value, with every character
    outside [A-Za-z0-9._=+-] replaced by `_`."""
    def text(value: Any) -> str:
        return json.dumps(value, sort_keys=True, separators=(",", ":")) if isinstance(value, (list, dict)) else str(value)

    pairs = [f"{key.rsplit('.', 1)[-1]}={text(value)}" for key, value in assignment]
    return re.sub(r"[^A-Za-z0-9._=+\-,]", "_", ",".join(pairs))


def variants(experiment: Experiment, grid: Mapping[str, list[Any]]) -> list[Variant]:
    """Every combination of the grid, each loaded and checked as an experiment with those values
    set (the same errors as `--set`, said for the variant); the grid is not part of a variant."""
    base = {k: v for k, v in experiment.to_plain().items() if k != GRID_KEY}
    keys = list(grid)
    found: list[Variant] = []
    for values in itertools.product(*(grid[k] for k in keys)):
        assignment = list(zip(keys, values))
        name = variant_name(assignment)
        extra = tuple(f"{k}={json.dumps(v)}" for k, v in assignment)
        try:
            loaded = load_experiment(base, extra, experiment.origins)
        except ExperimentError as exc:
            raise ExperimentError(f"grid variant {name}: {exc.problem}", file=exc.file, key=exc.key, given=exc.given,
                                  allowed=exc.allowed) from None
        found.append(Variant(name, extra, loaded))
    names = [v.name for v in found]
    if len(set(names)) < len(names):
        raise ExperimentError("two grid variants get the same folder name", key=GRID_KEY, given=names,
                              allowed="grid keys whose last parts differ")
    return found


def write_grid_file(folder: Path, grid: Mapping[str, list[Any]], found: Sequence[Variant]) -> None:
    """grid.json at the top of the grid's run folder: the keys, and each variant's overrides; a
    resumed grid keeps the variants trained before (values are added, never forgotten)."""
    from corl_inspect.files import write_text

    path = folder / GRID_FILE
    before = json.loads(path.read_text()) if path.is_file() else {"grid": {}, "variants": []}
    keys = {k: list(v) for k, v in before["grid"].items()}
    for key, values in grid.items():
        keys[key] = keys.get(key, []) + [v for v in values if v not in keys.get(key, [])]
    listed = [{"name": v.name, "overrides": list(v.overrides)} for v in found]
    names = {v["name"] for v in listed}
    write_text(path, json.dumps({"grid": keys, "variants": [v for v in before["variants"] if v["name"] not in names]
                                 + listed}, indent=1))


def expand_runs(folders: Sequence[Path]) -> list[Path]:
    """Run folders, each grid's replaced by its variant folders (in grid.json's order), and the
    Tune folder of experiments trained together (`train A --with B`) by their run folders."""
    out: list[Path] = []
    for folder in folders:
        out += variant_folders(folder) or together_folders(folder) or [Path(folder)]
    return out


def together_folders(folder: Path) -> list[Path] | None:
    """The run folders beside it that the Tune folder of a together-run links to (its
    `<experiment>@seed_<s>` links), by name; None for any other folder."""
    folder = Path(folder)
    if not folder.is_dir():
        return None
    targets = {p.resolve().parent for p in folder.glob("*@seed_*") if p.is_symlink()}
    beside = sorted((t for t in targets if t.parent == folder.resolve().parent), key=lambda t: t.name)
    return beside or None


def variant_folders(folder: Path) -> list[Path] | None:
    """The variant folders of a grid's run folder (from its grid.json), or None for a plain run."""
    path = Path(folder) / GRID_FILE
    if not path.is_file():
        return None
    return [Path(folder) / v["name"] for v in json.loads(path.read_text())["variants"]]
