from pathlib import Path

import pytest

from corl_inspect import load_experiment

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
BINARY = EXPERIMENTS / "inspection_binary.yaml"
BLINN_PHONG = EXPERIMENTS / "inspection_blinn_phong.yaml"


@pytest.fixture(scope="session", autouse=True)
def sb3_logs_in_the_tests_tmp(tmp_path_factory):
    """Stable-Baselines3 makes a folder in the system's /tmp (SB3-<date>) for every model unless
    SB3_LOGDIR names one: the tests' own temporary folder, so a test run leaves nothing behind."""
    import os

    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))


@pytest.fixture(scope="session")
def binary():
    return load_experiment(BINARY)


@pytest.fixture(scope="session")
def blinn_phong():
    return load_experiment(BLINN_PHONG)


@pytest.fixture(scope="session")
def ray_session():
    """One embedded Ray for the in-process training tests."""
    import ray

    from corl_inspect.training.sweep import _init_ray

    _init_ray(None, quiet=True)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="session")
def smoke_run(ray_session, tmp_path_factory):
    """The smoke experiment trained for two seeds: (run folder, printed lines, results)."""
    from corl_inspect.training.sweep import train

    out = tmp_path_factory.mktemp("runs")
    lines: list[str] = []
    results = train(load_experiment(EXPERIMENTS / "smoke.yaml", ["training.seeds=[0, 1]"]), out, printer=lines.append)
    return out / "smoke", lines, results
