"""`evaluate`: every seed's frozen, deterministic policy on the same seeded initial conditions.

Writes `RUN_DIR/eval/episodes.csv` (one row per seed and episode) and the summary
(`summary.md`, `summary.json`): IQM with 95 % stratified-bootstrap intervals over seeds of each
episode metric, and the outcome rates.
"""
from __future__ import annotations

import csv
import json
import logging
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from corl_inspect.evaluation.run_dir import MODULE_PATH, seed_runs
from corl_inspect.evaluation.statistics import iqm_interval
from corl_inspect.experiment import Experiment
from corl_inspect.rollout import first_episodes

EVAL_DIR = "eval"


def load_policy(checkpoint: Path):
    """The checkpoint's policy module, as a numpy function (no Ray needed)."""
    import torch
    from ray.rllib.core.rl_module.rl_module import RLModule

    from corl_inspect.training.policy import deterministic_policy

    torch.set_num_threads(1)
    for name in ("ray.rllib", "ray._common.deprecation"):  # a deprecation notice on every load
        logging.getLogger(name).setLevel(logging.ERROR)
    return deterministic_policy(RLModule.from_checkpoint(str((checkpoint / MODULE_PATH).resolve())))


def evaluation_overrides(experiment: Experiment, extra: Sequence[str]) -> list[str]:
    base = list(experiment.training.evaluation.overrides) if experiment.training else []
    return base + list(extra)


def episode_columns(experiment: Experiment) -> list[str]:
    return ["return", "length", *experiment.metrics]


def evaluate_run(run_dir: Path, episodes: int = 100, checkpoint: str = "final", overrides: Sequence[str] = (),
                 seed: int | None = None, reps: int = 10_000,
                 printer: Callable[[str], None] = print) -> dict[str, Any]:
    run_dir = Path(run_dir)
    seeds = seed_runs(run_dir)
    chosen = {s.seed: s.checkpoint(checkpoint) for s in seeds}  # every checkpoint exists before anything runs
    first = seeds[0].experiment()
    start_seed = seed if seed is not None else (first.training.evaluation.seed if first.training else 0)
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    for s in seeds:
        experiment = s.experiment(evaluation_overrides(s.experiment(), overrides))
        t0 = time.perf_counter()
        result = first_episodes(experiment, episodes, start_seed, load_policy(chosen[s.seed]))
        for r in result:
            rows.append({"seed": s.seed, "episode": r.pop("copy"), "checkpoint": chosen[s.seed].name, **r})
        printer(f"seed {s.seed}: {episodes} episodes from {chosen[s.seed].relative_to(run_dir)} "
                f"in {time.perf_counter() - t0:.1f} s")
    out = run_dir / EVAL_DIR
    out.mkdir(exist_ok=True)
    write_csv(out / "episodes.csv", rows)
    summary = summarise(first, rows, reps=reps)
    summary.update({"episodes_per_seed": episodes, "seeds": [s.seed for s in seeds], "start_seed": start_seed,
                    "checkpoint": checkpoint, "overrides": evaluation_overrides(first, overrides),
                    "seconds": round(time.perf_counter() - started, 1)})
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    (out / "summary.md").write_text(summary_markdown(first, summary))
    printer(f"wrote {out / 'episodes.csv'}, {out / 'summary.md'} and {out / 'summary.json'}")
    return summary


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)  # a half-written file never replaces a good one


def summarise(experiment: Experiment, rows: list[dict[str, Any]], reps: int = 10_000) -> dict[str, Any]:
    """IQM [95 % CI] over seeds and episodes of every episode column, and outcome rates."""
    seeds = sorted({r["seed"] for r in rows})
    episodes = sorted({r["episode"] for r in rows})
    index = {(r["seed"], r["episode"]): r for r in rows}
    metrics: dict[str, Any] = {}
    for i, name in enumerate(episode_columns(experiment)):
        matrix = np.array([[index[(s, e)][name] for e in episodes] for s in seeds], dtype=float)
        label, scale = label_of(experiment, name)
        estimate = iqm_interval(matrix, reps=reps, seed=i).scaled(scale)
        metrics[name] = {"label": label, "iqm": estimate.value, "ci95": [estimate.low, estimate.high]}
    outcomes = [c.key for c in experiment.section("dones")]
    rates = {o: float(np.mean([r["outcome"] == o for r in rows])) for o in outcomes}
    per_seed = {str(s): {o: float(np.mean([index[(s, e)]["outcome"] == o for e in episodes])) for o in outcomes}
                for s in seeds}
    return {"experiment": experiment.name, "metrics": metrics, "outcome_rates": rates, "outcome_rates_per_seed": per_seed}


def label_of(experiment: Experiment, name: str) -> tuple[str, float]:
    spec = experiment.data.get("metrics", {}).get(name, {})
    defaults = {"return": "total reward", "length": "episode length [steps]"}
    return spec.get("label") or defaults.get(name, name), float(spec.get("scale", 1.0))


def summary_markdown(experiment: Experiment, summary: dict[str, Any]) -> str:
    m = summary["metrics"]
    lines = [f"# Evaluation of {summary['experiment']}", "",
             f"{len(summary['seeds'])} seeds (" + ", ".join(map(str, summary["seeds"])) + f") x "
             f"{summary['episodes_per_seed']} episodes each, the same seeded starts (seed {summary['start_seed']}) "
             f"for every seed; deterministic policy, checkpoint `{summary['checkpoint']}`; "
             f"overrides: {', '.join(summary['overrides']) or 'none'}.",
             "Interquartile mean over seeds and episodes, with its 95 % stratified-bootstrap confidence interval"
             + (" (with a single seed the bootstrap over seeds has nothing to resample: the interval is a point)."
                if len(summary["seeds"]) < 2 else "."), "",
             "| " + " | ".join(v["label"] for v in m.values()) + " |",
             "|" + "---|" * len(m),
             "| " + " | ".join(f"{v['iqm']:.4g} [{v['ci95'][0]:.4g}, {v['ci95'][1]:.4g}]" for v in m.values()) + " |",
             "", "| outcome | rate |", "|---|---|"]
    lines += [f"| {o} | {100 * r:.1f} % |" for o, r in summary["outcome_rates"].items()]
    return "\n".join(lines) + "\n"
