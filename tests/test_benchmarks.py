"""The benchmark scripts run (so they cannot rot), on tiny sizes; time_to_result on a hand-made file."""
import json
import os
import subprocess
import sys

from tests.conftest import ROOT


def test_env_throughput_runs_both_models_and_methods_on_tiny_sizes():
    done = subprocess.run([sys.executable, "benchmarks/env_throughput.py", "--seconds", "0.05", "--sizes", "2", "3",
                           "--points", "20", "40"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    for model in ("binary", "blinn_phong"):
        for method in ("exact", "incremental"):
            assert sum(line.split()[:2] == [model, method] for line in lines) == 3, done.stdout  # single, E=2, E=3
    assert sum(line.split()[:1] in (["exact"], ["incremental"]) for line in lines) == 4, done.stdout  # 2 methods x 2 E


def test_env_throughput_alternates_env_and_yardstick_in_rounds():
    done = subprocess.run([sys.executable, "benchmarks/env_throughput.py", "--seconds", "0.02", "--sizes", "2",
                           "--methods", "incremental", "--points", "--rounds", "3"], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [line.split() for line in done.stdout.splitlines() if line.split()[:2] in (["binary", "incremental"],
                                                                                      ["blinn_phong", "incremental"])]
    assert len(rows) == 4, done.stdout  # 2 models x (single, E=2)
    assert all(float(row[-1]) > 0 for row in rows), done.stdout
    assert "medians of 3 alternating rounds" in done.stdout


def test_env_stages_times_every_stage_on_tiny_sizes():
    done = subprocess.run([sys.executable, "benchmarks/env_stages.py", "--model", "blinn_phong", "--sizes", "1", "3",
                           "--steps", "5"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    for size in (1, 3):
        assert f"blinn_phong, incremental, E={size}:" in done.stdout, done.stdout
    for label in ("sensors.camera", "sensors.cluster", "simulator.step", "_observation", "_info", "_rewards"):
        assert done.stdout.count(f"  {label} ") == 2, done.stdout


def test_rta_throughput_times_the_filter_on_and_in_shadow_on_tiny_sizes():
    done = subprocess.run([sys.executable, "-m", "benchmarks.rta_throughput", "--seconds", "0.05", "--sizes", "1", "3"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-3000:]
    rows = [line.split() for line in done.stdout.splitlines()[2:]]
    assert len(rows) == 8 and all(len(r) == 8 for r in rows), done.stdout  # 2 models x 2 actions x 2 sizes
    assert all(float(r[5]) > 0 and float(r[7]) > 0 for r in rows), done.stdout  # both ratios measured


def test_time_to_result_finds_the_first_evaluation_at_the_bar(tmp_path):
    header = "iteration,env_steps,wall_s,eval/inspected_fraction,eval/delta_v,eval/rate_success\n"
    rows = ["1,4000,30,,,",                 # no evaluation
            "2,8000,60,1.0,15.0,1.0",       # delta-V above the binary bar (14.46)
            "3,12000,90,0.997,10.0,1.0",    # inspected below 99.8 %
            "4,16000,120,0.9,10.0,0.9",
            "5,20000,150,0.999,14.0,1.0",   # the first at the bar
            "6,24000,180,1.0,9.0,1.0"]
    (tmp_path / "progress_seed_3.csv").write_text(header + "\n".join(rows) + "\n")
    (tmp_path / "progress_seed_4.csv").write_text(header + rows[0] + "\n" + rows[1] + "\n")
    done = subprocess.run([sys.executable, "benchmarks/time_to_result.py", "--binary", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    seed3 = next(line for line in done.stdout.splitlines() if line.split()[1:3] == ["seed", "3"])
    assert seed3.split()[3:] == ["20,000", "2.5"], done.stdout
    assert "not reached" in next(line for line in done.stdout.splitlines() if line.split()[1:3] == ["seed", "4"])
    assert "binary bar met by 1 of 2; env steps median 20,000, wall median 2.5 min" in done.stdout
    # a run that confirmed its bars: the first row whose evaluation and confirmation both meet it
    confirmed = tmp_path / "confirmed"
    confirmed.mkdir()
    head = header.strip() + ",confirm/inspected_fraction,confirm/delta_v,confirm/rate_success\n"
    (confirmed / "progress_seed_0.csv").write_text(head + "\n".join([
        "1,4000,30,,,,,,",
        "2,8000,60,1.0,10.0,1.0,1.0,10.0,0.9",   # the evaluation at the bar, its confirmation not (success)
        "3,12000,90,0.9,10.0,1.0,,,",            # not at the bar: no confirmation
        "4,16000,120,1.0,10.0,1.0,1.0,14.0,1.0",  # both at it
    ]) + "\n")
    done = subprocess.run([sys.executable, "benchmarks/time_to_result.py", "--binary", str(confirmed)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "binary bar met by 1 of 1; env steps median 16,000, wall median 2.0 min" in done.stdout
    # run folders: how the seeds filled the cores (seed 0 from 0 to 120 s, seed 1 from 60 to 240 s)
    run = tmp_path / "run"
    for seed, (created, wall) in enumerate([("2026-12-18T10:00:00+00:00", 120), ("2026-12-18T10:01:00+00:00", 180)]):
        (run / f"seed_{seed}").mkdir(parents=True)
        (run / f"seed_{seed}" / "run_info.json").write_text(json.dumps({"created": created}))
        (run / f"seed_{seed}" / "progress.csv").write_text(header + f"1,4000,{wall},1.0,10.0,1.0\n")
    done = subprocess.run([sys.executable, "benchmarks/time_to_result.py", "--binary", str(run)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "run: 2 seeds: their own wall times add up to 5.0 min; first start to last end 4.0 min; 2 cores busy " \
           "62 % of it" in done.stdout, done.stdout


def test_the_sb3_yardstick_runs_on_both_wrappers():
    import pytest

    pytest.importorskip("stable_baselines3")
    from benchmarks.sb3_ppo import run
    from corl_inspect import load_experiment

    experiment = load_experiment(ROOT / "experiments/smoke.yaml")
    for wrapper in ("gymnasium.make", "SB3VecEnv"):
        assert run(experiment, num_envs=2, batch=64, minibatch=32, epochs=1, iterations=1, wrapper=wrapper) > 0


def test_the_minimal_ppo_yardstick_runs_by_iterations():
    """The minimal loop as `train_throughput --interleaved` drives it: one iteration per `next()`,
    each giving the env steps it sampled; `run` times whole iterations of the same loop."""
    from benchmarks.minimal_ppo import iterate, run
    from corl_inspect import load_experiment
    from tests.conftest import EXPERIMENTS

    experiment = load_experiment(EXPERIMENTS / "smoke.yaml")
    loop = iterate(experiment, num_envs=2, batch=64, minibatch=32, epochs=1)
    assert [next(loop) for _ in range(3)] == [64, 64, 64]
    assert run(experiment, num_envs=2, batch=64, minibatch=32, epochs=1, iterations=2) > 0
