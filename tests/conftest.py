from pathlib import Path

import pytest

from corl_inspect import load_experiment

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
BINARY = EXPERIMENTS / "inspection_binary.yaml"
BLINN_PHONG = EXPERIMENTS / "inspection_blinn_phong.yaml"


@pytest.fixture(scope="session")
def binary():
    return load_experiment(BINARY)


@pytest.fixture(scope="session")
def blinn_phong():
    return load_experiment(BLINN_PHONG)
