"""Env-steps per second of the inspection environment, with a bare numpy step as the yardstick.

    .venv/bin/python benchmarks/env_throughput.py [--seconds 3] [--sizes 1 64 1024]
        [--methods exact incremental] [--points 100 400 1600]

For each illumination model and cluster method: the single gymnasium env and the vector env at
each size, full observation (with clustering), uniform random actions drawn ahead of time. The
yardstick, run in the same process, is a bare batched CW step plus cone and shadow tests with no
plugins, no clustering and no info; figures are also printed as ratios to it, since machines are
noisy. Then the cost against the number of chief points (binary model, the vector env at the
largest two sizes): each figure as a ratio to the first point count's.
Pin the process to one core for single-core figures: `taskset -c 0 ...`.
"""
from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import corl_inspect  # noqa: E402
from corl_inspect.load import load_experiment  # noqa: E402
from plugins.inspection.cw_dynamics import cw_matrices, zero_order_hold  # noqa: E402
from plugins.inspection.points import deserno_points  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODELS = {"binary": ROOT / "experiments/inspection_binary.yaml",
          "blinn_phong": ROOT / "experiments/inspection_blinn_phong.yaml"}


def timed(step, seconds: float) -> float:
    """Calls of `step` per second over about `seconds` (after a warm-up)."""
    for _ in range(10):
        step()
    calls, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        for _ in range(20):
            step()
        calls += 20
    return calls / elapsed


def yardstick(num_envs: int, seconds: float) -> float:
    """A bare numpy step of the same physics: CW step, Sun, cone and shadow test, no clustering."""
    rng = np.random.default_rng(0)
    ad, bd = zero_order_hold(*cw_matrices(0.001027, 12.0), 10.0)
    points = deserno_points(100, 10.0)
    x = np.concatenate([rng.uniform(-80, 80, (num_envs, 3)), np.zeros((num_envs, 3))], axis=1)
    sun = rng.uniform(0, 2 * np.pi, num_envs)
    inspected = np.zeros((num_envs, len(points)), dtype=bool)
    actions = rng.uniform(-1, 1, (64, num_envs, 3))
    k = [0]

    def step():
        nonlocal x, sun
        u = actions[k[0] % 64]
        k[0] += 1
        x = x @ ad.T + u @ bd.T
        sun = np.mod(sun - 0.01027, 2 * np.pi)
        s = np.stack([np.cos(sun), np.sin(sun), np.zeros_like(sun)], axis=1)
        inspected[...] |= (x[:, :3] @ points.T >= 100.0) & (s @ points.T > 0)
        return inspected.sum(axis=1)

    return timed(step, seconds) * num_envs


def experiment(path: Path, method: str, points: int | None = None):
    overrides = [f"env.sensors.cluster.method={method}"]
    if points is not None:
        overrides.append(f"env.simulator.num_points={points}")
    return load_experiment(path, overrides)


def vector_rate(exp, num_envs: int, seconds: float) -> float:
    env = corl_inspect.make_env(exp, num_envs=num_envs, seed=0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 3))
    k = [0]

    def step():
        env.step(actions[k[0] % 64])
        k[0] += 1

    return timed(step, seconds) * num_envs


def single_rate(exp, seconds: float) -> float:
    env = gym.make(corl_inspect.GYM_ID, experiment=exp, disable_env_checker=True)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, 3)).astype(np.float32)
    k = [0]

    def step():
        _, _, term, trunc, _ = env.step(actions[k[0] % 64])
        k[0] += 1
        if term or trunc:
            env.reset()

    return timed(step, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement, s")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024], help="vector env sizes E")
    parser.add_argument("--methods", nargs="+", default=["exact", "incremental"], choices=["exact", "incremental"],
                        help="cluster sensor methods")
    parser.add_argument("--points", type=int, nargs="*", default=[100, 400, 1600],
                        help="chief point counts for the cost-against-points table (none: skip it)")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'model':<12} {'cluster':<12} {'env':<14} {'steps/s':>12} {'x yardstick':>12}")
    for name, path in MODELS.items():
        for method in args.methods:
            exp = experiment(path, method)
            base = yardstick(1, args.seconds)
            rate = single_rate(exp, args.seconds)
            print(f"{name:<12} {method:<12} {'single':<14} {rate:>12,.0f} {rate / base:>12.2f}")
            for e in args.sizes:
                base = yardstick(e, args.seconds)
                rate = vector_rate(exp, e, args.seconds)
                print(f"{name:<12} {method:<12} {f'vector E={e}':<14} {rate:>12,.0f} {rate / base:>12.2f}", flush=True)
    print("yardstick: bare numpy CW step + cone + shadow test at the same E (no clustering, no info)")
    if not args.points:
        return
    print(f"\ncost against the points (binary), x = steps/s at {args.points[0]} points / steps/s here")
    print(f"{'cluster':<12} {'E':>6} " + " ".join(f"{f'{n} points':>13} {'x':>6}" for n in args.points))
    for method in args.methods:
        for e in args.sizes[-2:]:
            rates = [vector_rate(experiment(MODELS["binary"], method, n), e, args.seconds) for n in args.points]
            print(f"{method:<12} {e:>6} " + " ".join(f"{r:>13,.0f} {rates[0] / r:>6.1f}" for r in rates), flush=True)


if __name__ == "__main__":
    main()
