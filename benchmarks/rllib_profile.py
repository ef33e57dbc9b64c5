"""Where one RLlib training iteration spends its time: sampling, learning, evaluation, checkpoints.

    PYTHONPATH=. .venv/bin/python -m benchmarks.rllib_profile [--iterations 10] [--settings tuned paper]

For each setting, `ExperimentPPO` is built exactly as a trial builds it (sampling in the trial's
process, torch on one thread), one warm-up iteration runs, then `--iterations` iterations run
under cProfile. The split comes from the cumulative times of RLlib's and our entry points
(`SingleAgentEnvRunner.sample`, our `ExperimentVectorEnv.step` as RLlib calls it, the connector
pipelines, the module's forward pass, `LearnerGroup.update`, the learner connectors and GAE, the
torch update, the in-training evaluation), as shares of the iterations' total. A checkpoint (`save_to_path`) is timed on its own and
amortised over the experiment's `checkpoint_every`. The profiler inflates Python-heavy parts,
so the shares are indicative; the wall time without it is printed beside them.
Tune's reporting runs in another process (the trial's driver) and is not in this split.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "fatal")

import torch  # noqa: E402

from corl_inspect import load_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = {  # the experiment each setting trains, and what it changes
    "tuned": (ROOT / "experiments/tuned_binary.yaml", []),  # 16 envs, batch 4000, minibatch 500, 10 epochs
    "paper": (ROOT / "experiments/inspection_binary.yaml", []),  # 1 env, batch 1500, minibatch 1500, 30 epochs
    # the time-to-result study's recipe: tuned, with the RTA filter in the loop and its penalty
    "study": (ROOT / "experiments/time_to_result_binary.yaml", []),
}

# (label, file suffix, function name, caller file suffix(es) or None): the cumulative time of that
# function, counted only where it is called from that file when one is given
RUNNERS = ("env/single_agent_env_runner.py", "corl_inspect/training/env_runner.py")  # RLlib's sampler, our lean one
ENTRIES = {
    "sampling": ("env/single_agent_env_runner.py", "sample", None),
    "  env step (ours)": ("corl_inspect/vector_env.py", "step", "wrappers/vector/dict_info_to_list.py"),
    "  env step with RLlib's wrappers": ("rllib/env/env_runner.py", "_try_env_step", None),
    "  env-to-module connectors": ("connectors/env_to_module/env_to_module_pipeline.py", "__call__", None),
    "  module forward (exploration)": ("rl_module/torch/torch_rl_module.py", "forward_exploration",
                                       RUNNERS),
    "  module-to-env connectors": ("connectors/connector_pipeline_v2.py", "__call__", RUNNERS),
    "learning": ("core/learner/learner_group.py", "update", None),
    "  learner connectors (batch building with GAE)": ("connectors/learner/learner_connector_pipeline.py", "__call__",
                                                       None),
    "  of which GAE": ("connectors/learner/general_advantage_estimation.py", "__call__", None),
    "  torch update (forward, loss, backward, step)": ("core/learner/torch/torch_learner.py", "_update", None),
    "in-training evaluation": ("corl_inspect/training/algorithm.py", "evaluate_policy", None),
    "iteration": ("corl_inspect/training/algorithm.py", "step", None),
}


def cumulative(stats: pstats.Stats, where: str, name: str, caller: str | tuple[str, ...] | None) -> float:
    total = 0.0
    for (file, _, func), (_, _, _, ct, callers) in stats.stats.items():
        if func != name or not file.endswith(where):
            continue
        if caller is None:
            total += ct
        else:
            total += sum(c[3] for (cfile, _, _), c in callers.items() if cfile.endswith(caller))
    return total


def profile(setting: str, iterations: int) -> None:
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    path, overrides = SETTINGS[setting]
    experiment = load_experiment(path, overrides)
    algo = ExperimentPPO(config=ppo_config(experiment, seed=0))
    try:
        algo.train()  # warm-up: build, first sampling
        start, steps0 = time.perf_counter(), algo._steps_before
        for _ in range(2):
            algo.train()
        unprofiled = (algo._steps_before - steps0) / (time.perf_counter() - start)
        profiler = cProfile.Profile()
        profiler.enable()
        for _ in range(iterations):
            algo.train()
        profiler.disable()
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            algo.save_to_path(folder)
            checkpoint_s = time.perf_counter() - start
    finally:
        algo.stop()
    stats = pstats.Stats(profiler)
    times = {label: cumulative(stats, *entry) for label, entry in ENTRIES.items()}
    total = times.pop("iteration")
    a, t = experiment.algorithm, experiment.training
    print(f"\n{setting}: {path.name}, {a.num_envs_per_env_runner} envs, batch {a.train_batch_size}, minibatch "
          f"{a.minibatch_size}, {a.num_epochs} epochs, evaluation every {t.evaluation.every} iterations; "
          f"{iterations} iterations profiled, {total / iterations:.2f} s each under the profiler, "
          f"{unprofiled:,.0f} env-steps/s without it")
    print(f"{'part':<48} {'s / iteration':>14} {'share':>7}")
    sampled = times["sampling"] - sum(times[k] for k in ("  env step with RLlib's wrappers",
                                                         "  env-to-module connectors", "  module forward (exploration)",
                                                         "  module-to-env connectors"))
    rest = total - times["sampling"] - times["learning"] - times["in-training evaluation"]
    labels = list(times)
    labels.insert(labels.index("learning"), "  episode bookkeeping (the rest of sampling)")
    times["  episode bookkeeping (the rest of sampling)"] = sampled
    times["rest (metrics, callbacks, weight sync)"] = rest
    for label in [*labels, "rest (metrics, callbacks, weight sync)"]:
        seconds = times[label]
        print(f"{label:<48} {seconds / iterations:>14.3f} {seconds / total:>7.1%}")
    per_iteration = checkpoint_s / t.checkpoint_every
    print(f"{'checkpoint (timed alone, per iteration)':<48} {per_iteration:>14.3f} "
          f"{per_iteration / (total / iterations):>7.1%}   ({checkpoint_s:.2f} s every {t.checkpoint_every})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=10, help="iterations under the profiler per setting (10: one in-training evaluation)")
    parser.add_argument("--settings", nargs="+", default=["tuned", "paper"], choices=list(SETTINGS))
    args = parser.parse_args()
    import ray

    from corl_inspect.training.sweep import _init_ray

    torch.set_num_threads(1)
    _init_ray(None, quiet=True)
    print(f"ray {ray.__version__}, torch {torch.__version__}, {os.cpu_count()} cores")
    try:
        for setting in args.settings:
            profile(setting, args.iterations)
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
