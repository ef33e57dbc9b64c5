"""What a plugin author meets end to end: plugins from a file outside the package, from check to
report, their reward terms and dones in every log, and metrics built on their reward terms."""
import csv
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from corl_inspect import ExperimentError, ExperimentVectorEnv, load_experiment
from tests.conftest import EXPERIMENTS
from tests.test_training import _event_tags

CLI = [sys.executable, "-m", "corl_inspect.cli"]


def _run(args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # nothing on the path but the package
    done = subprocess.run([*CLI, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def test_a_plugin_file_outside_the_package_from_check_to_report(tmp_path):
    """experiments/ copied elsewhere (its own_plugins folder names speed.py by file): check,
    rollout, train, evaluate and report, without PYTHONPATH; the user's reward term and done
    appear by name in progress.csv, TensorBoard, the in-training and the final evaluation."""
    shutil.copytree(EXPERIMENTS, tmp_path / "exp")
    experiment = "exp/own_plugins/speed_limit.yaml"
    checked = _run(["check", experiment, "--list-modules"], tmp_path)
    assert str(tmp_path / "exp/own_plugins/speed.py") in checked.stdout
    assert "over_speed" in _run(["check", experiment], tmp_path).stdout
    assert "reward_over_speed" in _run(["rollout", experiment, "--episodes", "4"], tmp_path).stdout
    _run(["train", experiment, "--output", "runs"], tmp_path)
    run = tmp_path / "runs" / "speed_limit"
    _run(["evaluate", str(run), "--episodes", "4"], tmp_path)
    _run(["report", str(run), "--episodes", "0"], tmp_path)

    with (run / "seed_0" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    for column in ("train/reward_over_speed", "eval/reward_over_speed", "train/reward_delta_v", "train/rate_too_fast",
                   "eval/rate_too_fast"):
        assert rows[-1][column] != "", column
    assert float(rows[-1]["train/reward_over_speed"]) <= 0.0
    tags = _event_tags(run / "seed_0")
    assert {"train/reward_over_speed", "eval/reward_over_speed", "train/rate_too_fast"} <= set(tags)
    summary = json.loads((run / "eval" / "summary.json").read_text())
    assert "reward_over_speed" in summary["reward_terms"] and "too_fast" in summary["outcome_rates"]
    assert "reward_over_speed" not in summary["metrics"]  # the IQM table keeps the experiment's own metrics
    assert "| over_speed |" in (run / "eval" / "summary.md").read_text()
    with (run / "eval" / "episodes.csv").open() as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 4 and all(float(e["reward_over_speed"]) <= 0.0 for e in episodes)
    assert (run / "report" / "train_curves.png").is_file()


def test_a_metric_may_be_built_on_a_reward_term():
    experiment = load_experiment(EXPERIMENTS / "smoke.yaml", [
        "metrics.fuel_cost={info: reward_terms.delta_v, reduce: mean, label: mean delta-V term}"])
    env = ExperimentVectorEnv(experiment, num_envs=2)
    env.reset(seed=0)
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.full((2, 3), 0.5))
        if "episode" in info:
            break
    episode, ended = info["episode"], info["_episode"]
    assert ended.any() and (episode["l"][~ended] == 0).all()  # gymnasium's layout: 0 where no episode ended
    np.testing.assert_allclose(episode["fuel_cost"][ended], episode["reward_delta_v"][ended] / episode["l"][ended])
    with pytest.raises(ExperimentError, match="reward term") as err:
        load_experiment(EXPERIMENTS / "smoke.yaml", ["metrics.x={info: reward_terms.fuel, reduce: sum}"])
    assert "reward_terms.delta_v" in str(err.value)
    with pytest.raises(ExperimentError, match="metrics.reward_crash: the reward term 'crash' is summed"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["metrics.reward_crash={info: delta_v, reduce: sum}"])
