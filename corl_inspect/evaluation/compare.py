"""`compare`: several runs side by side, with published numbers as reference rows.

One table (each run's final evaluation: IQM [95 % CI] per metric, outcome rates, seeds, env steps
per seed) and one figure per curve source (each run's IQM over seeds and its 95 % band, one panel
per metric), written as `compare.md` and `<source>_curves.png` in the output folder. Besides run
folders, an evaluation folder (what `evaluate --output` or `pool` wrote: a `summary.json` with its
columns) gives a table row of its own, without curves or env steps: the same policies evaluated
two ways (e.g. with and without a safety filter) side by side.

A reference file (YAML) gives rows that were not run here, in the summaries' units, each with an
optional note (printed under the table):
    binary ray (paper): {seeds: 10, env_steps: 10000000, inspected_fraction: [99.83, 99.74, 99.91], ...,
                         note: "van Wijk et al., AAS 23-342, Table 3"}
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import yaml

from corl_inspect.errors import ExperimentError
from corl_inspect.grid import expand_runs
from corl_inspect.evaluation.curves import Curve, curve, progress_of
from corl_inspect.evaluation.plots import plot_compared
from corl_inspect.run_folder import PROGRESS_SOURCES, SUMMARY_JSON, RunFolder, read_summary

COUNTS = ("seeds", "env_steps")  # what a reference row may give besides its metrics and a note
NOTE = "note"


def read_reference(path: Path) -> dict[str, dict]:
    """Reference rows: name -> {metric: [iqm, low, high], seeds: N, env_steps: N, note: TEXT}, checked."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ExperimentError(f"cannot read the reference file: {exc}", file=str(path)) from None
    if not isinstance(data, dict):
        raise ExperimentError("a reference file maps row names to metrics", file=str(path), given=type(data).__name__)
    for name, row in data.items():
        if row is not None and not isinstance(row, dict):
            raise ExperimentError("a reference row maps metrics to [iqm, low, high]", file=str(path), key=str(name),
                                  given=row)
        for key, value in (row or {}).items():
            if key == NOTE:
                if not isinstance(value, str):
                    raise ExperimentError("a note is text", file=str(path), key=f"{name}.{key}", given=value)
                continue
            if key in COUNTS:
                if not isinstance(value, int) or value < 1:
                    raise ExperimentError("a positive whole number", file=str(path), key=f"{name}.{key}", given=value)
                continue
            ok = isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value)
            if not ok:
                raise ExperimentError("a metric is [iqm, low, high]", file=str(path), key=f"{name}.{key}",
                                      given=value, allowed=f"[iqm, low, high], {', '.join(COUNTS)} or {NOTE}")
    return {name: row or {} for name, row in data.items()}


def run_row(run_dir: Path) -> dict:
    """What the table shows of one run: its summary (or None), seeds and env steps per seed."""
    run = RunFolder(Path(run_dir))
    seeds = run.checked_seeds()  # a run folder, before its experiment's plugins are imported
    progress = progress_of(seeds)
    steps = [int(float(rows[-1]["env_steps"])) for rows in progress.values() if rows]
    summary = run.summary()  # an evaluation of some seeds (`evaluate --seeds`) counts those
    return {"name": run.path.name, "seeds": len(summary["seeds"]) if summary else len(seeds), "steps": steps,
            "summary": summary, "experiment": seeds[0].experiment(), "progress": progress}


def is_evaluation_folder(folder: Path) -> bool:
    """A folder holding an evaluation's summary.json and no seed folders (not a run folder)."""
    return (Path(folder) / SUMMARY_JSON).is_file() and not any(Path(folder).glob("seed_*"))


def evaluation_row(folder: Path) -> dict:
    """What the table shows of an evaluation folder: its summary and seeds (no training curves)."""
    summary = read_summary(Path(folder) / SUMMARY_JSON, ("columns", "metrics"),
                           "written before evaluations named their columns (2026-12-17); evaluate again")
    return {"name": Path(folder).name, "seeds": len(summary.get("seeds", [])), "steps": None, "summary": summary,
            "experiment": None, "progress": {}}


def shown_columns(summary: dict) -> tuple[list[str], dict[str, str]]:
    """The columns a table shows from a summary alone, as `Experiment.reported_columns` orders
    them (the metrics, then the return), and their labels."""
    shown = [c for c in summary["columns"] if not c["term"] and c["name"] not in ("return", "length")]
    names = [c["name"] for c in shown] + ["return"]
    labels = {c["name"]: c["label"] for c in summary["columns"]}
    return names, labels


def _cell(values) -> str:
    iqm, low, high = values
    return f"{iqm:.4g} [{low:.4g}, {high:.4g}]"


def _span(steps: list[int] | None) -> str:
    """'N' when every seed ran N env steps, else 'LOW-HIGH'; '0' for none; '' where unknown."""
    if steps is None:
        return ""
    low, high = (min(steps), max(steps)) if steps else (0, 0)
    return f"{low:,}" if low == high else f"{low:,}-{high:,}"


def table(rows: list[dict], reference: dict[str, dict], names: list[str], labels: dict[str, str],
          better: dict[str, str | None] | None = None) -> list[str]:
    """The comparison table; in each column whose metric says which way is `better`, the best
    run's IQM in bold (the reference rows are not ranked)."""
    better = better or {}
    iqms = {n: [r["summary"]["metrics"][n]["iqm"] for r in rows if r["summary"] and n in r["summary"]["metrics"]]
            for n in names}
    best = {n: (max if better.get(n) == "higher" else min)(iqms[n]) for n in names if better.get(n) and len(iqms[n]) > 1}
    outcomes = sorted({o for r in rows if r["summary"] for o in r["summary"]["outcome_rates"]})
    head = ["run", *(labels[n] for n in names), *outcomes, "seeds", "env steps per seed"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, ref in reference.items():
        cells = [_cell(ref[n]) if n in ref else "" for n in names]
        counts = [f"{ref[k]:,}" if k in ref else "" for k in COUNTS]
        lines.append("| " + " | ".join([name, *cells, *([""] * len(outcomes)), *counts]) + " |")
    for r in rows:
        s = r["summary"]
        if s is None:
            cells = ["not evaluated"] + [""] * (len(names) + len(outcomes) - 1)
        else:
            m = s["metrics"]
            cells = [("**{}**" if n in best and m[n]["iqm"] == best[n] else "{}").format(
                _cell([m[n]["iqm"], *m[n]["ci95"]])) if n in m else "" for n in names]
            cells += [f"{100 * s['outcome_rates'].get(o, 0.0):.1f} %" for o in outcomes]
        lines.append("| " + " | ".join([r["name"], *cells, str(r["seeds"]), _span(r["steps"])]) + " |")
    return lines


def compare_runs(run_dirs: list[Path], out: Path, reference: Path | None = None, reps: int = 1000,
                 printer: Callable[[str], None] = print) -> Path:
    folders: list[Path] = []
    for d in map(Path, run_dirs):  # a grid: one row per variant; an evaluation folder: one row
        folders += [d] if is_evaluation_folder(d) else expand_runs([d])
    names_seen = [d.name for d in folders]
    if len(set(names_seen)) != len(names_seen):
        raise ExperimentError("two runs share a folder name; the table could not tell them apart",
                              given=names_seen)
    ref = read_reference(reference) if reference else {}
    rows = [evaluation_row(d) if is_evaluation_folder(d) else run_row(d) for d in folders]
    first = next((r["experiment"] for r in rows if r["experiment"] is not None), None)
    if first is not None:
        names = list(first.reported_columns)
        measures = {n: first.measure(n) for n in names}
        labels, better = {n: m.label for n, m in measures.items()}, {n: m.better for n, m in measures.items()}
    else:  # evaluation folders only: the first one's columns, nothing ranked
        names, labels = shown_columns(rows[0]["summary"])
        measures, better = {}, {}
    for r in rows:  # a metric only some runs have (a safety filter's interventions), before the return
        if r["summary"] and "columns" in r["summary"]:
            extra, extra_labels = shown_columns(r["summary"])
            for n in extra:
                if n not in names:
                    names.insert(names.index("return") if "return" in names else len(names), n)
                    labels.setdefault(n, extra_labels[n])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# Comparison: {', '.join(names_seen)}", "",
             "Final evaluation of each run (`corl-inspect evaluate`): IQM over seeds and episodes "
             "[95 % stratified-bootstrap CI]; outcome rates over all episodes.", "",
             *table(rows, ref, names, labels, better),
             "", "Bold: the best run in a column whose metric says which way is better (`metrics.<name>.better`)."]
    notes = [f"- {name}: {row[NOTE]}" for name, row in ref.items() if NOTE in row]
    if notes:
        lines += ["", *notes]
    for source, title in PROGRESS_SOURCES.items() if measures else ():
        panels: list[tuple[list[tuple[str, Curve]], str, float]] = []
        for n in (n for n in names if n in measures):
            runs = [(r["name"], curve(r["progress"], f"{source}/{n}", reps=reps)) for r in rows if r["progress"]]
            panels.append((runs, measures[n].label, measures[n].scale))
        if any(len(c.steps) for runs, _, _ in panels for _, c in runs):
            path = plot_compared(panels, out / f"{source}_curves.png", title)
            lines += ["", f"## {title}", "", f"![{title}]({path.name})"]
    (out / "compare.md").write_text("\n".join(lines) + "\n")
    printer(f"wrote {out / 'compare.md'}")
    return out / "compare.md"
