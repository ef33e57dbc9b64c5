"""What the RTA filter costs: env-steps per second with and without it, in the same process.

    PYTHONPATH=. .venv/bin/python -m benchmarks.rta_throughput [--seconds 3] [--sizes 1 1024]

For each illumination model, the paper's experiment and the same with `experiments/parts/rta.yaml`
under `env.filters` (everything else equal), at each size, under uniform random actions drawn
ahead of time (which make the filter intervene on most steps: the expensive case) and under
zero actions (where it passes the command on: the common case of a trained policy). Printed as
env-steps/s and as the ratio with/without. Under random actions the filtered env flies another
trajectory (no crashes, no departures, so fewer restarts), so the same filter in shadow mode
(`shadow: true`: it solves for the nearest allowed force on every step but passes the policy's
own, so the trajectory is the bare env's) is timed beside it: its ratio is the filter's own cost
where it would intervene. Pin to one core for per-core figures: `taskset -c 0`.
"""
from __future__ import annotations

import argparse
import os
import platform

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

import corl_inspect  # noqa: E402
from benchmarks.env_throughput import MODELS, ROOT, timed  # noqa: E402

FILTER = ROOT / "experiments/parts/rta.yaml"


def with_filter(path, shadow: bool = False) -> corl_inspect.Experiment:
    data = corl_inspect.load_experiment(path).to_plain()
    data["env"]["filters"] = yaml.safe_load(FILTER.read_text())
    data["env"]["filters"]["rta"]["shadow"] = shadow
    return corl_inspect.load_experiment(data)


def rate(experiment, num_envs: int, seconds: float, actions: str) -> float:
    env = corl_inspect.make_env(experiment, num_envs=num_envs, seed=0)
    env.reset(seed=0)
    drawn = (np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 3)) if actions == "random"
             else np.zeros((64, num_envs, 3)))
    k = [0]

    def step():
        env.step(drawn[k[0] % 64])
        k[0] += 1

    return timed(step, seconds) * num_envs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement, s")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 1024], help="vector env sizes E")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'model':<12} {'actions':<8} {'E':>5} {'without':>10} {'with RTA':>10} {'ratio':>6} {'shadow':>10} "
          f"{'ratio':>6}")
    for name, path in MODELS.items():
        plain, filtered, shadow = corl_inspect.load_experiment(path), with_filter(path), with_filter(path, True)
        for actions in ("random", "zero"):
            for e in args.sizes:
                base = rate(plain, e, args.seconds, actions)
                guarded = rate(filtered, e, args.seconds, actions)
                watching = rate(shadow, e, args.seconds, actions)
                print(f"{name:<12} {actions:<8} {e:>5} {base:>10,.0f} {guarded:>10,.0f} {guarded / base:>6.2f} "
                      f"{watching:>10,.0f} {watching / base:>6.2f}", flush=True)


if __name__ == "__main__":
    main()
