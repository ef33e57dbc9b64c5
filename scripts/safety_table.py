"""docs/results.md's safety table: per model, the full-scale policies (10 seeds x 2 M env steps,
100 evaluation episodes per seed) with the filter on and off, from their committed summaries.

    .venv/bin/python scripts/safety_table.py [--readme]

Prints a markdown table: success, crash, lost and timeout rates, the filter's interventions per
episode and its summed correction (IQM, where it guards), and the delta-V IQM with its 95 % CI.
A row whose results folder is not there yet says so. `--readme`: the README's shorter table, one
row per recipe, the filter on and off side by side.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "results"
ROWS = {  # model -> (policy, filter at evaluation, results folder)
    "binary": [
        ("`tuned_binary` (trained without it)", "off", "safety/tuned_binary_10_seeds"),
        ("the same policies", "**on**", "safety/tuned_binary_10_seeds_with_rta"),
        ("`tuned_binary_rta_penalty` (in the loop, -0.1 per N corrected)", "**on**", "tuned_binary_rta_penalty"),
        ("the same policies", "off", "safety/tuned_binary_rta_penalty_without_rta"),
        ("`tuned_binary_rta` (in the loop, no penalty)", "**on**", "safety/tuned_binary_rta"),
        ("the same policies", "off", "safety/tuned_binary_rta_without_rta"),
        ("`tuned_binary_rta_shadow_approach_teacher` (shadow, -0.1 per N it would correct, range and range rate "
         "observed, the filter teaching)", "off", "safety/tuned_binary_rta_shadow_approach_teacher"),
        ("the same policies", "**on**", "safety/tuned_binary_rta_shadow_approach_teacher_with_rta"),
    ],
    "Blinn-Phong": [
        ("`tuned_blinn_phong` (trained without it)", "off", "safety/tuned_blinn_phong_10_seeds"),
        ("the same policies", "**on**", "safety/tuned_blinn_phong_10_seeds_with_rta"),
        ("`tuned_blinn_phong_rta_penalty` (in the loop, -0.1 per N corrected)", "**on**",
         "tuned_blinn_phong_rta_penalty"),
        ("the same policies", "off", "safety/tuned_blinn_phong_rta_penalty_without_rta"),
        ("`tuned_blinn_phong_rta` (in the loop, no penalty)", "**on**", "safety/tuned_blinn_phong_rta"),
        ("the same policies", "off", "safety/tuned_blinn_phong_rta_without_rta"),
    ],
}
OUTCOMES = ("success", "crash", "lost", "timeout")


def summary_of(folder: str) -> dict | None:
    """The committed summary of results/FOLDER (10 seeds x 100 episodes), None where not run yet."""
    path = RESULTS / folder / "summary.json"
    if not path.is_file():
        return None
    summary = json.loads(path.read_text())
    if len(summary["seeds"]) != 10 or summary["episodes_per_seed"] != 100:
        raise SystemExit(f"{path}: {len(summary['seeds'])} seeds x {summary['episodes_per_seed']} episodes, not 10 x 100")
    return summary


def rate(summary: dict, outcome: str) -> str:
    return f"{100 * summary['outcome_rates'].get(outcome, 0.0):.1f} %"


def row(model: str, policy: str, guarded: str, folder: str) -> str:
    summary = summary_of(folder)
    if summary is None:
        return f"| {model} | {policy} | {guarded} | not yet run ({folder}) |" + " |" * 5
    metrics = summary["metrics"]
    interventions = ""
    if guarded != "off" and "rta_interventions" in metrics:
        interventions = f"{metrics['rta_interventions']['iqm']:.0f}, {metrics['rta_correction']['iqm']:.1f} N corrected"
    dv = metrics["delta_v"]
    cells = [rate(summary, o) for o in OUTCOMES]
    return (f"| {model} | {policy} | {guarded} | {' | '.join(cells)} | {interventions} | "
            f"{dv['iqm']:.2f} [{dv['ci95'][0]:.2f}, {dv['ci95'][1]:.2f}] |")


def readme_rows() -> list[str]:
    """One row per recipe: its name, then with the filter success, timeout and delta-V IQM, then
    without it success, crash and lost (the rows of ROWS in pairs, the filter on and off)."""
    lines = ["| recipe (10 seeds x 2 M env steps) | with the filter: success | timeout | delta-V IQM [m/s] "
             "| without it: success | crash | lost |", "|---|---|---|---|---|---|---|"]
    for model, rows in ROWS.items():
        for first, second in zip(rows[::2], rows[1::2]):
            on, off = (first, second) if first[1] != "off" else (second, first)
            name = first[0] if first[0] != "the same policies" else second[0]
            guarded, alone = summary_of(on[2]), summary_of(off[2])
            if guarded is None or alone is None:
                lines.append(f"| {model}: {name.strip()} | not yet run |" + " |" * 5)
                continue
            lines.append(f"| {model}: {name.strip()} | {rate(guarded, 'success')} | {rate(guarded, 'timeout')} | "
                         f"{guarded['metrics']['delta_v']['iqm']:.2f} | {rate(alone, 'success')} | "
                         f"{rate(alone, 'crash')} | {rate(alone, 'lost')} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", action="store_true", help="the README's table: one row per recipe")
    if parser.parse_args().readme:
        print("\n".join(readme_rows()))
        return
    print("| model | policy (10 seeds x 2 M env steps) | filter at evaluation | success | crash | lost | timeout "
          "| interventions per episode (IQM) | delta-V [m/s] (IQM, 95 % CI) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for model, rows in ROWS.items():
        for policy, guarded, folder in rows:
            print(row(model, policy, guarded, folder))


if __name__ == "__main__":
    main()
