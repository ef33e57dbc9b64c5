"""Where one step of the vector env spends its time: each pipeline stage and plugin, timed.

    .venv/bin/python benchmarks/env_stages.py [--model binary] [--method incremental]
        [--sizes 1 1024] [--steps 300]

Each stage of `corl_inspect.pipeline.Pipeline` (and each sensor, the simulator's step and
restarts, the episode bookkeeping) is wrapped in a timer, and the env runs uniform random
actions (the throughput benchmark's). The figures are microseconds per step and each one's
share of the step; nested entries (episodes.add inside _info) are counted in both. The timers
add about a microsecond per entry, so the total is a little above `env_throughput.py`'s.
The last line times, untimed and alternating, the env's step beside its plugins called alone in
the pipeline's order with nothing around them: what any work on the pipeline itself could win.
Pin the process to one core: `taskset -c 0 ...`.
"""
from __future__ import annotations

import argparse
import collections
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import corl_inspect  # noqa: E402
from corl_inspect.load import load_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("_checked", "_act", "_filter", "_end_flags", "_rewards", "_outcomes", "_observation", "_info")


def timed_env(model: str, method: str, num_envs: int, seconds: collections.defaultdict):
    """The env with every stage wrapped to add its wall time to `seconds[label]`."""
    exp = load_experiment(ROOT / f"experiments/inspection_{model}.yaml", [f"env.sensors.cluster.method={method}"])
    env = corl_inspect.make_env(exp, num_envs=num_envs, seed=0)
    pipeline = env.pipeline

    def wrap(obj, name: str, label: str) -> None:
        inner = getattr(obj, name)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            out = inner(*args, **kwargs)
            seconds[label] += time.perf_counter() - start
            return out

        setattr(obj, name, timed)

    for stage in STAGES:
        wrap(pipeline, stage, stage)
    wrap(pipeline.simulator, "step", "simulator.step")
    wrap(pipeline.simulator, "reset", "simulator.reset (restarts)")
    for sensor in pipeline.sensors:
        wrap(sensor.plugin, "measure", f"sensors.{sensor.key}")
    wrap(pipeline.episodes, "add", "episodes.add (in _info)")
    return env


def plugins_alone(model: str, method: str, num_envs: int, steps: int, rounds: int = 3) -> tuple[float, float]:
    """Seconds per step of (the env, its plugins alone), medians of `rounds` alternating runs.
    The plugins alone: the same plugins called in the pipeline's order with no pipeline around
    them (the actions checked, the actuator, the simulator, each sensor, done, reward and
    observation part, one concatenation; no filters, outcome codes, episode bookkeeping, info
    or restarts: every copy restarts together every 400 steps, outside the timing). The env's
    step less this is what the pipeline's own work costs."""
    exp = load_experiment(ROOT / f"experiments/inspection_{model}.yaml", [f"env.sensors.cluster.method={method}"])
    env = corl_inspect.make_env(exp, num_envs=num_envs, seed=0)
    pipeline = env.pipeline
    sim, started = pipeline.simulator, np.zeros(num_envs, dtype=bool)
    (actuator,) = pipeline.actuators  # the inspection experiments' one
    sensors, dones = [(s.key, s.plugin) for s in pipeline.sensors], [(d.key, d.plugin) for d in pipeline.dones]
    rewards, parts = [r.plugin for r in pipeline.rewards], [o.plugin for o in pipeline.observations]

    def bare_step(actions):
        actions = pipeline._checked(actions, started)
        signals = {actuator.key: actuator.plugin.act(actions)}
        sim.step(signals[actuator.key])
        signals["sim"], signals["episode"] = sim.state, {"step": pipeline.steps}
        for key, sensor in sensors:
            signals[key] = sensor.measure(signals, started)
        flags = signals["dones"] = {key: done.check(signals) for key, done in dones}
        reward = sum(r.compute(signals, flags) for r in rewards)
        return np.concatenate([o.observe(signals) for o in parts], axis=1, dtype=np.float32, casting="unsafe"), reward

    actions = np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 3))

    def timed_loop(step) -> float:
        env.reset(seed=0)
        elapsed = 0.0
        for k in range(50 + steps):
            if k == 50:
                elapsed = 0.0
            start = time.perf_counter()
            step(actions[k % 64])
            elapsed += time.perf_counter() - start
            if k % 400 == 399:
                env.reset()
        return elapsed / steps

    runs = [(timed_loop(env.step), timed_loop(bare_step)) for _ in range(rounds)]
    return float(np.median([r[0] for r in runs])), float(np.median([r[1] for r in runs]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", choices=["binary", "blinn_phong"], default="binary")
    parser.add_argument("--method", choices=["exact", "incremental"], default="incremental")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 1024], help="vector env sizes E")
    parser.add_argument("--steps", type=int, default=300, help="timed steps per size (E = 1: ten times as many)")
    args = parser.parse_args()
    for num_envs in args.sizes:
        seconds: collections.defaultdict = collections.defaultdict(float)
        env = timed_env(args.model, args.method, num_envs, seconds)
        env.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (64, num_envs, 3))
        for k in range(50):
            env.step(actions[k % 64])
        seconds.clear()
        steps = args.steps * (10 if num_envs == 1 else 1)
        start = time.perf_counter()
        for k in range(steps):
            env.step(actions[k % 64])
        total = (time.perf_counter() - start) / steps
        print(f"{args.model}, {args.method}, E={num_envs}: {total * 1e6:,.0f} us a step, "
              f"{num_envs / total:,.0f} env-steps/s")
        for label, value in sorted(seconds.items(), key=lambda kv: -kv[1]):
            print(f"  {label:<28} {value / steps * 1e6:9.1f} us {value / steps / total:7.1%}")
        whole, alone = plugins_alone(args.model, args.method, num_envs, steps)
        print(f"  untimed, beside each other: the env {whole * 1e6:,.1f} us a step, its plugins alone (no pipeline) "
              f"{alone * 1e6:,.1f} us ({num_envs / alone:,.0f} env-steps/s): the pipeline's own work "
              f"{(whole - alone) / whole:.0%} of the step")


if __name__ == "__main__":
    main()
