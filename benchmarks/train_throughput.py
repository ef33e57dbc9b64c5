"""End-to-end PPO training speed (sampling + learning), RLlib against a minimal loop doing the same work.

    PYTHONPATH=. .venv/bin/python -m benchmarks.train_throughput [--iterations-paper 8] [--iterations-tuned 4]
        [--variants lean rllib_runner rllib rllib_learner] [--settings paper tuned] [--interleaved --rounds 12]

Two settings of the binary experiment: the paper's (1 env, batch 1500, minibatch 1500, 30 epochs)
and a throughput-tuned one (32 envs, batch 8192, minibatch 512, 10 epochs). For each: env-steps/s
of `ExperimentPPO` (RLlib, sampling in the trial's process, torch on one thread) and of
`benchmarks/minimal_ppo.py` on the same env with the same network, batch, minibatch and epochs,
and the ratio; RLlib once per `--variants` choice: `lean` (our sampling connectors and env
runner), `rllib_runner` (our connectors, RLlib's SingleAgentEnvRunner), `rllib` (RLlib's default
connector pipelines and env runner), `rllib_learner` (our sampling, RLlib's own PPOTorchLearner
with its NaN checks); all four train bit-identically. `--interleaved` builds
every variant's algorithm in one process and alternates their `train()` calls round by round, so
that the machine's drift falls on all alike, with the minimal loop as the first of them
(`--no-minimal` leaves it out); it prints each one's rate and the median over rounds of its rate
over the first one's in the same round (no SB3). Where Stable-Baselines3 is installed (the `bench` extra), its PPO
on the same work is a second yardstick (`benchmarks/sb3_ppo.py`; `--no-sb3` leaves it out). Time
is measured from the first iteration's end, so set-up is left out.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "fatal")

import torch  # noqa: E402

from corl_inspect import load_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BINARY = ROOT / "experiments/inspection_binary.yaml"
SETTINGS = {
    "paper": dict(num_envs=1, batch=1500, minibatch=1500, epochs=30),
    "tuned": dict(num_envs=32, batch=8192, minibatch=512, epochs=10),
}


VARIANTS = {"lean": ("lean", "lean"), "rllib_runner": ("lean", "rllib"), "rllib": ("rllib", "rllib"),
            "rllib_learner": ("lean", "lean")}  # connectors, runner
DEFAULT_VARIANTS = ["lean", "rllib_runner", "rllib"]


def experiment_for(s: dict, variant: str = "lean"):
    connectors, runner = VARIANTS[variant]
    return load_experiment(BINARY, [f"algorithm.connectors={connectors}", f"algorithm.env_runner={runner}",
                                    f"algorithm.num_envs_per_env_runner={s['num_envs']}",
                                    f"algorithm.train_batch_size={s['batch']}",
                                    f"algorithm.minibatch_size={s['minibatch']}",
                                    f"algorithm.num_epochs={s['epochs']}", "training.evaluation.every=0"])


def algorithm_for(s: dict, variant: str):
    """`ExperimentPPO` for the setting and variant (`rllib_learner`: RLlib's PPOTorchLearner)."""
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    config = ppo_config(experiment_for(s, variant), seed=0)
    if variant == "rllib_learner":
        from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner

        config = config.learners(learner_class=PPOTorchLearner).framework(torch_skip_nan_gradients=False)
    return ExperimentPPO(config=config)


def rllib_rate(s: dict, variant: str, iterations: int) -> float:
    algo = algorithm_for(s, variant)
    try:
        first = algo.train()  # warm-up: build, first sampling
        start, steps0 = time.perf_counter(), first["env_steps_total"]
        for _ in range(iterations):
            result = algo.train()
        return (result["env_steps_total"] - steps0) / (time.perf_counter() - start)
    finally:
        algo.stop()


def interleaved(s: dict, variants: list[str], rounds: int, minimal: bool = True) -> None:
    """Each variant's algorithm (and the minimal loop, first) built side by side; round r runs one
    iteration of each in turn (the order rotated every round) and times it; each ratio is taken
    within a round, to the first in the list (the minimal loop where it runs)."""
    import statistics

    from benchmarks.minimal_ppo import iterate

    algos = {v: algorithm_for(s, v) for v in variants}
    try:
        steppers = {}
        if minimal:
            loop = iterate(experiment_for(s), s["num_envs"], s["batch"], s["minibatch"], s["epochs"])
            steppers["minimal"] = lambda: next(loop)
        for v, algo in algos.items():
            seen = [0]

            def step(algo=algo, seen=seen) -> int:
                total = algo.train()["env_steps_total"]
                steps, seen[0] = total - seen[0], total
                return steps
            steppers[v] = step
        for step in steppers.values():
            step()  # warm-up: build, first sampling
        names = list(steppers)
        rates: dict[str, list[float]] = {n: [] for n in names}
        for r in range(rounds):
            for n in names[r % len(names):] + names[:r % len(names)]:
                start = time.perf_counter()
                steps = steppers[n]()
                rates[n].append(steps / (time.perf_counter() - start))
        first = names[0]
        for n in names:
            ratio = statistics.median(a / b for a, b in zip(rates[n], rates[first]))
            print(f"{n:<12} median {statistics.median(rates[n]):>8,.0f} env-steps/s over {rounds} rounds, "
                  f"min {min(rates[n]):,.0f}, max {max(rates[n]):,.0f}; median ratio to {first}: {ratio:.3f}",
                  flush=True)
    finally:
        for a in algos.values():
            a.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations-paper", type=int, default=8)
    parser.add_argument("--iterations-tuned", type=int, default=4)
    parser.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS, choices=list(VARIANTS))
    parser.add_argument("--interleaved", action="store_true",
                        help="alternate the variants' iterations in one process (ratios within a round)")
    parser.add_argument("--rounds", type=int, default=12, help="rounds of --interleaved")
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--no-minimal", action="store_true", help="--interleaved without the minimal loop")
    parser.add_argument("--no-sb3", action="store_true", help="leave out the Stable-Baselines3 yardstick")
    args = parser.parse_args()
    import ray

    from benchmarks.minimal_ppo import run as minimal_run
    from corl_inspect.training.sweep import _init_ray

    torch.set_num_threads(1)
    sb3_available = importlib.util.find_spec("stable_baselines3") is not None
    _init_ray(None, quiet=True)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, "
          f"torch {torch.__version__}, ray {ray.__version__}")
    if args.interleaved:
        for name in args.settings:
            s = SETTINGS[name]
            print(f"{name}: {s}", flush=True)
            interleaved(s, args.variants, args.rounds, minimal=not args.no_minimal)
        ray.shutdown()
        return
    print(f"{'setting':<8} {'sampling':<12} {'RLlib steps/s':>14} {'minimal steps/s':>16} {'RLlib / minimal':>16}")
    for name in args.settings:
        s = SETTINGS[name]
        iterations = args.iterations_paper if name == "paper" else args.iterations_tuned
        rllib = {v: rllib_rate(s, v, iterations) for v in args.variants}
        experiment = experiment_for(s)
        minimal_run(experiment, s["num_envs"], s["batch"], s["minibatch"], s["epochs"], iterations=1)  # warm-up
        minimal = minimal_run(experiment, s["num_envs"], s["batch"], s["minibatch"], s["epochs"], iterations)
        for c, rate in rllib.items():
            print(f"{name:<8} {c:<12} {rate:>14,.0f} {minimal:>16,.0f} {rate / minimal:>16.2f}", flush=True)
        if sb3_available and not args.no_sb3:
            from benchmarks.sb3_ppo import run as sb3_run

            for wrapper in ("gymnasium.make", "SB3VecEnv"):
                rate = sb3_run(experiment, s["num_envs"], s["batch"], s["minibatch"], s["epochs"], iterations, wrapper)
                print(f"{name:<8} SB3 PPO on {wrapper}: {rate:,.0f} env-steps/s, {rate / minimal:.2f} of minimal, "
                      f"RLlib (lean) / SB3 {rllib.get('lean', next(iter(rllib.values()))) / rate:.2f}", flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
