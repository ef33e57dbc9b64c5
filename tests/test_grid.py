"""A grid of variants x seeds as one Tune run: `grid:` / `--grid`, variant folders, and compare
reading a grid into one table."""
import json

import pytest
import yaml

from corl_inspect import load_experiment
from corl_inspect.errors import ExperimentError
from corl_inspect.grid import grid_of, parse_grid_option, variant_name, variants
from corl_inspect.files import read_csv
from tests.conftest import EXPERIMENTS

SMOKE = EXPERIMENTS / "smoke.yaml"
GRID = ["env.rewards.delta_v.weight=0.01,0.02", "algorithm.lr=1e-4,3e-4"]


def test_grid_options_values_and_names():
    assert parse_grid_option("algorithm.lr=1e-4,3.0e-4") == ("algorithm.lr", [1e-4, 3e-4])
    assert parse_grid_option("algorithm.hidden=[32, 32],[64]") == ("algorithm.hidden", [[32, 32], [64]])
    assert variant_name([("env.rewards.delta_v.weight", 0.02), ("algorithm.hidden", [32, 32])]) == \
        "weight=0.02,hidden=_32,32_"
    with pytest.raises(ExperimentError, match="KEY=V1,V2"):
        parse_grid_option("algorithm.lr")
    experiment = load_experiment(SMOKE)
    with pytest.raises(ExperimentError, match="twice"):
        grid_of(experiment, ["algorithm.lr=0.1,0.1"])


def test_a_bad_grid_value_is_refused_before_ray_starts(tmp_path):
    from corl_inspect.cli import main

    experiment = load_experiment(SMOKE)
    with pytest.raises(ExperimentError, match="grid variant lr=-1") as exc:
        variants(experiment, grid_of(experiment, ["algorithm.lr=0.001,-1"]))
    assert exc.value.key == "algorithm.lr"
    assert main(["train", str(SMOKE), "--grid", "env.rewards.delta_v.weight=0.01,nonsense",
                 "--output", str(tmp_path)]) == 2
    assert not (tmp_path / "smoke").exists()
    # a grid in the file is checked the same way
    bad = tmp_path / "grid.yaml"
    bad.write_text(f"extends: {SMOKE}\ngrid: {{env.rewards.no_such_reward.weight: [1, 2]}}\n")
    with pytest.raises(ExperimentError, match="grid variant"):
        variants(load_experiment(bad), grid_of(load_experiment(bad)))


def test_each_variant_trains_with_its_own_settings(ray_session):
    """A trial carries its variant's experiment, and its PPO settings come from it."""
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import env_config, ppo_config

    base = load_experiment(SMOKE)
    variant = variants(base, grid_of(base, ["algorithm.lr=3e-4"]))[0]
    config = {**ppo_config(base).to_dict(), "seed": 3,
              "env_config": {**env_config(variant.experiment), "variant": variant.name, "continue_from": {}}}
    algo = ExperimentPPO(config=config)
    try:
        assert algo.config.lr == pytest.approx(3e-4) and algo.config.seed == 3
        assert algo.experiment.algorithm.lr == pytest.approx(3e-4)
    finally:
        algo.stop()


def test_a_2x2_grid_of_2_seeds_is_one_run_of_8_trials(ray_session, tmp_path):
    from corl_inspect.evaluation.compare import compare_runs
    from corl_inspect.evaluation.evaluate import evaluate_run
    from corl_inspect.grid import expand_runs
    from corl_inspect.training.sweep import train

    lines = []
    results = train(load_experiment(SMOKE, ["training.seeds=[0, 1]"]), tmp_path, printer=lines.append,
                    grid_options=GRID)
    assert len(results) == 8 and all(r.status == "TERMINATED" for r in results)
    run = tmp_path / "smoke"
    grid = json.loads((run / "grid.json").read_text())
    names = [v["name"] for v in grid["variants"]]
    assert names == ["weight=0.01,lr=0.0001", "weight=0.01,lr=0.0003", "weight=0.02,lr=0.0001",
                     "weight=0.02,lr=0.0003"]
    for v in grid["variants"]:
        for seed in (0, 1):
            folder = run / v["name"] / f"seed_{seed}"
            resolved = yaml.safe_load((folder / "experiment.yaml").read_text())
            weight, lr = (float(o.split("=", 1)[1]) for o in v["overrides"])
            assert resolved["env"]["rewards"]["delta_v"]["weight"] == weight
            assert float(resolved["algorithm"]["lr"]) == lr and "grid" not in resolved
            assert resolved["training"]["seeds"] == [seed]
            # the curriculum starts from the variant's weight (then falls by 0.001 per block)
            first = read_csv(folder / "progress.csv")[0]
            assert float(first["curriculum/delta_v_weight"]) == pytest.approx(weight - 0.002)
    assert {r.folder for r in results} == {run / n / f"seed_{s}" for n in names for s in (0, 1)}
    for variant in expand_runs([run]):
        evaluate_run(variant, episodes=4, reps=100, printer=lambda _: None)
    text = compare_runs([run], tmp_path / "compare", reps=100, printer=lambda _: None).read_text()
    rows = [line for line in text.splitlines() if line.startswith("| weight=")]
    assert [row.split(" | ")[0].strip("| ") for row in rows] == names
    head = next(line for line in text.splitlines() if line.startswith("| run |")).strip("| ").split(" | ")
    cells = [row.strip("| ").split(" | ") for row in rows]
    for column in ("delta-V [m/s]", "total reward"):  # better: lower, and the return's higher
        i = head.index(column)
        marked = [c[i] for c in cells if c[i].startswith("**")]
        values = [float(c[i].strip("*").split(" [")[0]) for c in cells]
        assert len(marked) >= 1
        best = min(values) if column == "delta-V [m/s]" else max(values)
        assert all(float(m.strip("*").split(" [")[0]) == best for m in marked)


def test_a_grid_resumes_extends_and_adds_values(ray_session, tmp_path):
    """Resumed to a larger budget with one more value on a grid key: the trained variants go on
    from their checkpoints, the new value's variant trains from the start, grid.json keeps all."""
    from corl_inspect.training.sweep import train

    experiment = load_experiment(SMOKE, ["training.seeds=[0]"])
    train(experiment, tmp_path, printer=lambda _: None, grid_options=["env.rewards.delta_v.weight=0.01,0.02"])
    lines = []
    results = train(load_experiment(SMOKE, ["training.seeds=[0]", "training.timesteps=960"]), tmp_path,
                    resume=True, printer=lines.append, grid_options=["env.rewards.delta_v.weight=0.01,0.02,0.03"])
    said = "\n".join(lines)
    assert len(results) == 3 and all(r.status == "TERMINATED" for r in results)
    assert "weight=0.01 seed 0: continues from checkpoint_000001 (iteration 2" in said
    assert "weight=0.03 seed 0: new in this run folder" in said
    run = tmp_path / "smoke"
    for name in ("weight=0.01", "weight=0.02", "weight=0.03"):
        progress = read_csv(run / name / "seed_0" / "progress.csv")
        assert [int(r["iteration"]) for r in progress] == [1, 2, 3, 4], name
    grid = json.loads((run / "grid.json").read_text())
    assert [v["name"] for v in grid["variants"]] == ["weight=0.01", "weight=0.02", "weight=0.03"]
    with pytest.raises(ExperimentError, match="resumed with its grid"):
        train(load_experiment(SMOKE, ["training.seeds=[0]", "training.timesteps=960"]), tmp_path, resume=True,
              printer=lambda _: None)


def test_a_grid_of_budgets_trains_each_variant_to_its_own(ray_session, tmp_path):
    """Each trial stops at its own experiment's budget, not at the sweep's."""
    from corl_inspect.training.sweep import train

    results = train(load_experiment(SMOKE), tmp_path, printer=lambda _: None,
                    grid_options=["training.timesteps=480,960"])
    assert sorted((r.variant, r.iterations, r.status) for r in results) == [
        ("timesteps=480", 2, "TERMINATED"), ("timesteps=960", 4, "TERMINATED")], results
