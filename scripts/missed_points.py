"""Which points a trained policy leaves uninspected when an episode times out, and why: per
missed point, how often it is missed, where it lies, and in how many of the steps after the
policy's last new point it was above the deputy's horizon, lit, and both.

    .venv/bin/python scripts/missed_points.py runs/quickstart_blinn_phong --episodes 100 \\
        --set env.filters=@experiments/parts/rta.yaml

Runs the evaluation's starts (training.evaluation.seed, the evaluation overrides, then --set)
with each seed's final policy, recording every step (the report's episode recorder). "Above
the horizon" and "lit" are geometric tests with a sphere of the chief's radius at the origin
(above the horizon: p . n >= r, the point not hidden by the sphere, a necessary condition of
being in view, so its count is an upper bound; lit by the binary ray model: n . s > 0; n the
point's outward normal, p the deputy's position, s the Sun direction); the Blinn-Phong model
accepts a subset of the lit ones. The step counts are summed over episodes, per episode the
largest over its missing points.
"""
from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from corl_inspect.evaluation.episode_record import record_episodes
from corl_inspect.load import evaluation_experiment
from corl_inspect.policy import load_policy
from corl_inspect.run_folder import RunFolder


def after_last_point(record) -> dict:
    """For one timed-out episode: the step of its last new point, the points still missing, and
    per missing point the steps after it with the point in view, lit, and both."""
    counts = record.done.sum(axis=1)
    last = int(np.flatnonzero(counts == counts[-1])[0])
    missing = np.flatnonzero(~record.done[-1])
    radius = float(np.linalg.norm(record.points[0]))
    normals = record.points[missing] / radius
    position, light = record.position[last:], record.light[last:]
    in_view = position @ normals.T >= radius  # (T, M)
    lit = light @ normals.T > 0.0
    return {"last": last, "missing": missing, "view": in_view.sum(0), "lit": lit.sum(0),
            "both": (in_view & lit).sum(0), "steps": len(position),
            "distance": np.linalg.norm(position, axis=1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    run = RunFolder(args.run_dir)
    plan = run.load_plan("final")
    print(plan.describe())
    for s in run.seeds():
        experiment = evaluation_experiment(s.experiment(), args.overrides)
        records = record_episodes(experiment, load_policy(plan.checkpoints[s.seed]), list(range(args.episodes)),
                                  experiment.evaluation_seed)
        timeouts = [r for r in records if r.outcome == "timeout"]
        print(f"\nseed {s.seed}: {len(timeouts)} of {len(records)} episodes time out")
        if not timeouts:
            continue
        missed, stats = Counter(), []
        for r in timeouts:
            found = after_last_point(r)
            missed.update(found["missing"].tolist())
            stats.append(found)
        points = timeouts[0].points
        radius = float(np.linalg.norm(points[0]))
        print("| point | missed in | position [m] | normal's elevation [deg] | most sunlight (max n.s) |")
        print("|---|---|---|---|---|")
        for index, n in missed.most_common():
            normal = points[index] / radius
            print(f"| {index} | {n} | {np.round(points[index], 2).tolist()} | "
                  f"{np.degrees(np.arcsin(normal[2])):.1f} | {np.hypot(normal[0], normal[1]):.3f} |")
        steps = sum(f["steps"] for f in stats)
        view = sum(int(f["view"].max()) for f in stats)
        both = sum(int(f["both"].max()) for f in stats)
        far = np.median([np.median(f["distance"]) for f in stats])
        print(f"after the last new point ({steps} steps over {len(stats)} episodes, median distance {far:.0f} m): "
              f"a missing point above the horizon on {view} steps, above the horizon and lit on {both}")


if __name__ == "__main__":
    main()
