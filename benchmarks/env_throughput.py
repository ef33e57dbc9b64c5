"""Env-steps per second of the inspection environment, with a bare numpy step as the yardstick.

    .venv/bin/python benchmarks/env_throughput.py [--seconds 3] [--sizes 1 64 1024]
        [--methods exact incremental] [--points 100 400 1600] [--rounds 1]

For each illumination model and cluster method: the single gymnasium env and the vector env at
each size, full observation (with clustering), uniform random actions drawn ahead of time. The
yardstick, run in the same process, is a bare batched CW step plus cone and shadow tests with no
plugins, no clustering and no info; figures are also printed as ratios to it, since machines are
noisy; with `--rounds R` the env and its yardstick alternate R times and the medians are printed,
which holds on a machine whose speed drifts within a run. Then the cost against the number of chief points (binary model, the vector env at the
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


def yardstick_step(num_envs: int):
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

    return step


def experiment(path: Path, method: str, points: int | None = None):
    overrides = [f"env.sensors.cluster.method={method}"]
    if points is not None:
        overrides.append(f"env.simulator.num_points={points}")
    return load_experiment(path, overrides)


def vector_step(exp, num_envs: int):
    env = corl_inspect.make_env(exp, num_envs=num_envs, seed=0)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 3))
    k = [0]

    def step():
        env.step(actions[k[0] % 64])
        k[0] += 1

    return step


def vector_rate(exp, num_envs: int, seconds: float) -> float:
    return timed(vector_step(exp, num_envs), seconds) * num_envs


def single_step(exp):
    env = gym.make(corl_inspect.GYM_ID, experiment=exp, disable_env_checker=True)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, 3)).astype(np.float32)
    k = [0]

    def step():
        _, _, term, trunc, _ = env.step(actions[k[0] % 64])
        k[0] += 1
        if term or trunc:
            env.reset()

    return step


def paired_rates(env_step, num_envs: int, seconds: float, rounds: int) -> tuple[float, float]:
    """(env-steps/s, x yardstick) of `env_step` at `num_envs` copies: with `rounds` > 1 the env
    and the yardstick alternate, `seconds` each, and both figures are the medians over the
    rounds of each round's rate and of its ratio to the yardstick beside it."""
    base_step = yardstick_step(num_envs)
    rates, ratios = [], []
    for _ in range(rounds):
        base = timed(base_step, seconds) * num_envs
        rate = timed(env_step, seconds) * num_envs
        rates.append(rate)
        ratios.append(rate / base)
    return float(np.median(rates)), float(np.median(ratios))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="time per measurement, s")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024], help="vector env sizes E")
    parser.add_argument("--methods", nargs="+", default=["exact", "incremental"], choices=["exact", "incremental"],
                        help="cluster sensor methods")
    parser.add_argument("--rounds", type=int, default=1,
                        help="alternate env and yardstick this many times per row, `--seconds` each; print "
                             "medians (the ratio is then robust to a machine whose speed drifts)")
    parser.add_argument("--points", type=int, nargs="*", default=[100, 400, 1600],
                        help="chief point counts for the cost-against-points table (none: skip it)")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'model':<12} {'cluster':<12} {'env':<14} {'steps/s':>12} {'x yardstick':>12}")
    for name, path in MODELS.items():
        for method in args.methods:
            exp = experiment(path, method)
            rate, ratio = paired_rates(single_step(exp), 1, args.seconds, args.rounds)
            print(f"{name:<12} {method:<12} {'single':<14} {rate:>12,.0f} {ratio:>12.2f}")
            for e in args.sizes:
                rate, ratio = paired_rates(vector_step(exp, e), e, args.seconds, args.rounds)
                print(f"{name:<12} {method:<12} {f'vector E={e}':<14} {rate:>12,.0f} {ratio:>12.2f}", flush=True)
    print("yardstick: bare numpy CW step + cone + shadow test at the same E (no clustering, no info)"
          + (f"; medians of {args.rounds} alternating rounds" if args.rounds > 1 else ""))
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
