"""Where a trained policy's delta-V goes: the share of the summed |action| (so of the L1
delta-V) spent in commands of each size, per seed, on the evaluation's starts.

    .venv/bin/python scripts/action_magnitudes.py runs/tuned_blinn_phong --episodes 50

Actions are the deterministic policy's, clipped to [-1, 1] (fractions of full thrust) before the
env's actuators; a command the thrusters' deadband cuts is counted at the size it was asked, and
the last column says how much of the asked sum lies outside the deadband and so reaches the
thrusters (with the step shape, exactly what is spent).
"""
from __future__ import annotations

import argparse

import numpy as np

from corl_inspect.load import evaluation_experiment
from corl_inspect.policy import load_policy
from corl_inspect.rollout import first_episodes
from corl_inspect.run_folder import RunFolder

EDGES = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0)


def shares(actions: np.ndarray, edges=EDGES) -> np.ndarray:
    """Share of sum(|a|) in each [edges[i], edges[i+1]) bin (the last bin includes 1)."""
    size = np.abs(actions).ravel()
    bins = np.clip(np.searchsorted(edges, size, side="right") - 1, 0, len(edges) - 2)
    return np.bincount(bins, weights=size, minlength=len(edges) - 1) / size.sum()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--checkpoint", default="final")
    args = parser.parse_args()
    labels = [f"[{lo:g}, {hi:g})" for lo, hi in zip(EDGES[:-1], EDGES[1:])]
    print("| seed | median delta-V [m/s] | " + " | ".join(labels) + " | fired |")
    print("|---" * (len(labels) + 3) + "|")
    for s in RunFolder(args.run_dir).seeds():
        experiment = evaluation_experiment(s.experiment())
        policy, seen = load_policy(s.checkpoint(args.checkpoint)), []

        def recorded(obs):
            action = np.clip(policy(obs), -1.0, 1.0)
            seen.append(action)
            return action

        episodes = first_episodes(experiment, args.episodes, experiment.evaluation_seed, recorded)
        median = np.median([e["delta_v"] for e in episodes])
        # copies that already ended keep stepping (their actions are ignored): count only live ones
        live = np.concatenate(_live_actions(seen, [e["length"] for e in episodes]))
        deadband = experiment.parameter("actuators.thrusters.deadband")
        fired = np.abs(live)[np.abs(live) >= deadband].sum() / np.abs(live).sum()
        print(f"| {s.seed} | {median:.2f} | " + " | ".join(f"{100 * x:.0f} %" for x in shares(live))
              + f" | {100 * fired:.0f} % |")


def _live_actions(seen: list[np.ndarray], lengths: list[int]) -> list[np.ndarray]:
    steps = np.arange(len(seen))[:, None]
    alive = steps < np.asarray(lengths)[None, :]  # (T, E): copy e still in its episode at step t
    return [a[alive[t]] for t, a in enumerate(seen)]


if __name__ == "__main__":
    main()
