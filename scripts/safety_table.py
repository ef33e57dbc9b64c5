"""docs/results.md's safety table: per model, the full-scale policies (10 seeds x 2 M env steps,
100 evaluation episodes per seed) with the filter on and off, from their committed summaries.

    .venv/bin/python scripts/safety_table.py

Prints a markdown table: success, crash, lost and timeout rates, the filter's interventions per
episode and its summed correction (IQM, where it guards), and the delta-V IQM with its 95 % CI.
A row whose results folder is not there yet says so.
"""
from __future__ import annotations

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


def row(model: str, policy: str, guarded: str, folder: str) -> str:
    path = RESULTS / folder / "summary.json"
    if not path.is_file():
        return f"| {model} | {policy} | {guarded} | not yet run ({folder}) |" + " |" * 5
    summary = json.loads(path.read_text())
    if len(summary["seeds"]) != 10 or summary["episodes_per_seed"] != 100:
        raise SystemExit(f"{path}: {len(summary['seeds'])} seeds x {summary['episodes_per_seed']} episodes, not 10 x 100")
    metrics, rates = summary["metrics"], summary["outcome_rates"]
    interventions = ""
    if guarded != "off" and "rta_interventions" in metrics:
        interventions = f"{metrics['rta_interventions']['iqm']:.0f}, {metrics['rta_correction']['iqm']:.1f} N corrected"
    dv = metrics["delta_v"]
    cells = [f"{100 * rates.get(o, 0.0):.1f} %" for o in OUTCOMES]
    return (f"| {model} | {policy} | {guarded} | {' | '.join(cells)} | {interventions} | "
            f"{dv['iqm']:.2f} [{dv['ci95'][0]:.2f}, {dv['ci95'][1]:.2f}] |")


def main() -> None:
    print("| model | policy (10 seeds x 2 M env steps) | filter at evaluation | success | crash | lost | timeout "
          "| interventions per episode (IQM) | delta-V [m/s] (IQM, 95 % CI) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for model, rows in ROWS.items():
        for policy, guarded, folder in rows:
            print(row(model, policy, guarded, folder))


if __name__ == "__main__":
    main()
