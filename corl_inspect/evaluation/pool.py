"""`pool`: evaluations of disjoint seeds of one experiment, joined into one summary.

A sweep whose seeds were trained in parts (on other days, machines or clusters), each part's run
folder evaluated on its own, pools into the summary that one evaluation of all the seeds would
have written: the same rows, the same bootstrap, bit for bit (each seed is evaluated alone on the
same seeded starts, and the bootstrap resamples within seeds). The parts must agree on the
evaluated experiment (its digest: the resolved files and overrides; seeds, description and report
aside), the episodes, the starts, the checkpoint choice, the bootstrap and the columns; no seed may
be in two parts.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from corl_inspect.errors import ExperimentError
from corl_inspect.evaluation.evaluate import summarise_rows
from corl_inspect.evaluation.summary import summary_markdown
from corl_inspect.run_folder import EPISODES_FILE, EVAL_DIR, SUMMARY_JSON, SUMMARY_MD, read_summary
from corl_inspect.files import read_csv, write_csv, write_text

SAME = ("experiment", "experiment_digest", "episodes_per_seed", "start_seed", "checkpoint", "bootstrap_reps",
        "columns")  # what every part's summary.json must give alike


@dataclass(frozen=True)
class Part:
    """One evaluation: its folder, its summary.json and its episode rows (seed and episode as ints)."""

    folder: Path
    summary: dict[str, Any]
    rows: list[dict[str, Any]]


def pool_evaluations(folders: Sequence[Path], output: Path, printer: Callable[[str], None] = print) -> dict[str, Any]:
    """Pool the evaluations in `folders` (eval folders, or run folders holding eval/) into `output`."""
    if len(folders) < 2:
        raise ExperimentError("pool needs at least two evaluations", given=[str(f) for f in folders])
    parts = [read_part(Path(f)) for f in folders]
    output = Path(output)
    for part in parts:  # writing there would replace a part's own files (or hide them behind new ones)
        mine = {part.folder.resolve(), *([part.folder.parent.resolve()] if part.folder.name == EVAL_DIR else [])}
        if output.resolve() in mine:
            raise ExperimentError("the output is one of the evaluations pooled (or its run folder); name another "
                                  "folder", file=str(output))
    first = parts[0]
    for part in parts[1:]:
        for key in SAME:
            if part.summary[key] != first.summary[key]:
                raise ExperimentError(f"differs from {first.folder / SUMMARY_JSON} ({_short(first.summary[key])}); "
                                      "only evaluations of the same experiment, episodes, starts, checkpoint and "
                                      "bootstrap pool", file=str(part.folder / SUMMARY_JSON), key=key,
                                      given=_short(part.summary[key]))
        if part.summary.get("actions", "mean") != first.summary.get("actions", "mean"):  # older: the mean
            raise ExperimentError(f"acted otherwise than {first.folder / SUMMARY_JSON} "
                                  f"({first.summary.get('actions', 'mean')}); only evaluations whose policies "
                                  "acted alike pool", file=str(part.folder / SUMMARY_JSON), key="actions",
                                  given=part.summary.get("actions", "mean"))
        if list(part.rows[0]["text"]) != list(first.rows[0]["text"]):
            raise ExperimentError(f"its columns differ from {first.folder / EPISODES_FILE}'s", key="columns",
                                  file=str(part.folder / EPISODES_FILE), given=_short(list(part.rows[0]["text"])))
    owner: dict[int, Path] = {}
    for part in parts:
        for seed in part.summary["seeds"]:
            if seed in owner:
                raise ExperimentError(f"seed {seed} is also in {owner[seed] / SUMMARY_JSON}; pooled parts hold "
                                      "disjoint seeds", file=str(part.folder / SUMMARY_JSON), key="seeds", given=seed)
            owner[seed] = part.folder
    rows = sorted((r for p in parts for r in p.rows), key=lambda r: (r["seed"], r["episode"]))
    s = first.summary
    summary = summarise_rows(s["experiment"], s["columns"], list(s["outcome_rates"]), rows, reps=s["bootstrap_reps"])
    summary.update({"experiment_digest": s["experiment_digest"], "episodes_per_seed": s["episodes_per_seed"],
                    "seeds": sorted(owner), "start_seed": s["start_seed"], "checkpoint": s["checkpoint"],
                    "actions": s.get("actions", "mean"),
                    "overrides": s["overrides"], "seconds": round(sum(p.summary.get("seconds", 0.0) for p in parts), 1),
                    "pooled_from": [{"folder": str(p.folder), "seeds": p.summary["seeds"],
                                     "overrides": p.summary["overrides"], "code": p.summary.get("code"),
                                     "checkpoints": p.summary.get("checkpoints")} for p in parts]})
    texts = {SUMMARY_JSON: json.dumps(summary, indent=1), SUMMARY_MD: summary_markdown(summary)}  # before writing
    output.mkdir(parents=True, exist_ok=True)
    write_csv(output / EPISODES_FILE, [r["text"] for r in rows], columns=first.rows[0]["text"].keys())
    for name, text in texts.items():
        write_text(output / name, text)
    printer(f"pooled {len(owner)} seeds from {len(parts)} evaluations into {output / SUMMARY_MD}")
    return summary


def read_part(folder: Path) -> Part:
    """An eval folder's summary and episodes, checked against each other."""
    if not (folder / SUMMARY_JSON).is_file() and (folder / EVAL_DIR / SUMMARY_JSON).is_file():
        folder = folder / EVAL_DIR  # a run folder
    path = folder / SUMMARY_JSON
    if not path.is_file():
        raise ExperimentError(f"no {SUMMARY_JSON} here: not an evaluation (`corl-inspect evaluate` writes one into "
                              f"RUN/{EVAL_DIR}/)", file=str(folder))
    summary = read_summary(path, (*SAME, "seeds", "outcome_rates", "overrides"),
                           "written before evaluations could pool; evaluate the run again")
    text_rows = read_csv(folder / EPISODES_FILE)
    if not text_rows:
        raise ExperimentError("missing or empty: the evaluation's episodes are needed to pool it",
                              file=str(folder / EPISODES_FILE))
    names = [c["name"] for c in summary["columns"]]
    absent = [n for n in ("seed", "episode", "outcome", *names) if n not in text_rows[0]]
    if absent:
        raise ExperimentError(f"has no column {absent[0]!r} that {SUMMARY_JSON} names", file=str(folder / EPISODES_FILE))
    rows = []
    for line, r in enumerate(text_rows, start=2):  # the header is line 1
        try:
            rows.append({"seed": int(r["seed"]), "episode": int(r["episode"]), "outcome": r["outcome"],
                         **{n: float(r[n]) for n in names}, "text": r})
        except (TypeError, ValueError):
            raise ExperimentError(f"line {line} is not a whole episode row (a number missing or unreadable)",
                                  file=str(folder / EPISODES_FILE), given=_short(dict(r))) from None
    expected = {(s, e) for s in summary["seeds"] for e in range(summary["episodes_per_seed"])}
    found = [(r["seed"], r["episode"]) for r in rows]
    if len(found) != len(expected) or set(found) != expected:
        raise ExperimentError(f"its rows are not seeds {summary['seeds']} x episodes 0-{summary['episodes_per_seed'] - 1}"
                              f", once each, as {SUMMARY_JSON} says", file=str(folder / EPISODES_FILE))
    return Part(folder, summary, rows)


def _short(value: Any) -> Any:
    text = repr(value)
    return value if len(text) <= 80 else text[:77] + "..."
