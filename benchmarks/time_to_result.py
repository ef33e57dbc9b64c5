"""Env steps and wall time per seed until the in-training evaluation first meets the bar (and its confirmation, where run).

    .venv/bin/python benchmarks/time_to_result.py [--binary FOLDER ...] [--blinn-phong FOLDER ...]

Each FOLDER is a results folder (progress_seed_<s>.csv files) or a run folder (seed_<s>/progress.csv).
The bar (issue 16, from the paper's figures): the in-training evaluation's means over its
episodes reach inspected >= 99.8 % (binary) / 98.8 % (Blinn-Phong), delta-V <= 14.46 / 13.00 m/s
and success >= 95 %. The wall time is the seed's own (`wall_s`: from its start, on the one CPU it
had, the in-training evaluations included). No yardstick: this reads finished runs; the machine
and the neighbours a seed shared it with are those of the run (docs/performance.md says which).
"""
from __future__ import annotations

import argparse
import csv
import json
import statistics
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BARS = {  # model -> (inspected fraction, delta-V m/s, success rate)
    "binary": (0.998, 14.46, 0.95),
    "blinn_phong": (0.988, 13.00, 0.95),
}
DEFAULTS = {
    "binary": ["results/quickstart", "results/tuned_binary"],
    "blinn_phong": ["results/quickstart_blinn_phong", "results/tuned_blinn_phong",
                    "results/tuned_blinn_phong_rta_penalty"],
}


def progress_files(folder: Path) -> dict[int, Path]:
    """label -> its progress.csv, in a results folder, a run folder or a grid's variant folders."""
    found = {f"seed {p.stem.rsplit('_', 1)[1]}": p for p in folder.glob("progress_seed_*.csv")}
    found |= {f"seed {p.parent.name.rsplit('_', 1)[1]}": p for p in folder.glob("seed_*/progress.csv")}
    found |= {f"{p.parent.parent.name} seed {p.parent.name.rsplit('_', 1)[1]}": p
              for p in folder.glob("*/seed_*/progress.csv") if not p.parent.parent.is_symlink()}
    if not found:
        raise SystemExit(f"{folder}: no progress_seed_<s>.csv, seed_<s>/progress.csv or <variant>/seed_<s>/progress.csv")
    return dict(sorted(found.items()))


def first_at_bar(path: Path, bar: tuple[float, float, float]) -> tuple[int, float] | None:
    """(env steps, wall s) of the first row whose evaluation meets the bar, and where the run
    confirmed the bars its evaluations met (`confirm/` columns: training.evaluation.confirm_episodes),
    whose confirmation meets it too; None if none does."""
    inspected, delta_v, success = bar
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        needed = ["env_steps", "wall_s", "eval/inspected_fraction", "eval/delta_v", "eval/rate_success"]
        missing = [c for c in needed if c not in (reader.fieldnames or [])]
        if missing:
            raise SystemExit(f"{path}: no column {', '.join(missing)} (an in-training evaluation with the "
                             "inspection metrics is needed)")
        sources = ["eval", "confirm"] if "confirm/rate_success" in (reader.fieldnames or []) else ["eval"]
        for row in reader:
            if any(not row.get(f"{s}/inspected_fraction") for s in sources):
                continue  # no evaluation (or no confirmation) at this iteration
            if all(float(row[f"{s}/inspected_fraction"]) >= inspected and float(row[f"{s}/delta_v"]) <= delta_v
                   and float(row[f"{s}/rate_success"]) >= success for s in sources):
                return int(float(row["env_steps"])), float(row["wall_s"])
    return None


def seed_spans(folder: Path) -> list[tuple[float, float]]:
    """(start, end) in Unix seconds of each seed of a run folder: its start from run_info.json
    (written when the trial started), its end that plus the last progress row's wall_s; none
    for a results folder (it keeps one run_info)."""
    spans = []
    for info in sorted(folder.glob("seed_*/run_info.json")):
        progress = info.parent / "progress.csv"
        rows = list(csv.DictReader(progress.open(newline=""))) if progress.is_file() else []
        if rows:
            start = datetime.fromisoformat(json.loads(info.read_text())["created"]).timestamp()
            spans.append((start, start + float(rows[-1]["wall_s"])))
    return spans


def packing(spans: list[tuple[float, float]], cores: int) -> str:
    """The seeds' own wall time, the span from the first start to the last end, and how busy
    `cores` cores were over it."""
    own = sum(end - start for start, end in spans)
    span = max(end for _, end in spans) - min(start for start, _ in spans)
    return (f"{len(spans)} seeds: their own wall times add up to {own / 60:.1f} min; first start to last end "
            f"{span / 60:.1f} min; {cores} cores busy {100 * own / (cores * span):.0f} % of it")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", nargs="*", type=Path, help="folders trained on the binary model")
    parser.add_argument("--blinn-phong", nargs="*", type=Path, help="folders trained on the Blinn-Phong model")
    parser.add_argument("--cores", type=int, default=2, help="cores the runs shared, for the packing line (default 2)")
    args = parser.parse_args()
    chosen = {"binary": args.binary, "blinn_phong": args.blinn_phong}
    if all(v is None for v in chosen.values()):
        chosen = {m: [ROOT / f for f in folders] for m, folders in DEFAULTS.items()}
    print(f"{'folder':<36} {'seed':<16} {'env steps':>11} {'wall [min]':>10}")
    for model, folders in chosen.items():
        for folder in folders or []:
            reached = []
            files = progress_files(folder)
            for label, path in files.items():
                hit = first_at_bar(path, BARS[model])
                reached.append(hit)
                steps, wall = (f"{hit[0]:,}", f"{hit[1] / 60:.1f}") if hit else ("not reached", "")
                print(f"{folder.name:<36} {label:<16} {steps:>11} {wall:>10}")
            met = [h for h in reached if h]
            print(f"  {model} bar met by {len(met)} of {len(files)}" + (
                f"; env steps median {statistics.median(h[0] for h in met):,.0f}, wall median "
                f"{statistics.median(h[1] for h in met) / 60:.1f} min, max {max(h[1] for h in met) / 60:.1f} min"
                if met else ""))
    # run folders (not results folders): how the seeds filled the cores, each model and all together
    spans = {folder: seed_spans(folder) for folders in chosen.values() for folder in folders or []}
    if all(spans.values()) and spans:
        for folder, found in spans.items():
            print(f"  {folder.name}: {packing(found, args.cores)}")
        if len(spans) > 1:
            print(f"  all: {packing([s for found in spans.values() for s in found], args.cores)}")


if __name__ == "__main__":
    main()
