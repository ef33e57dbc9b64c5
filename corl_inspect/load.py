"""`load_experiment`: read an experiment and check it completely, before anything runs.

Three layers of checks, each failing with one `ExperimentError` naming file and key: the
file's shape and each plugin's parameters (`experiment.read_experiment`), then the references
between plugins, by a dry assembly of one copy (`assembly.assemble`), which is dropped.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from corl_inspect.assembly import assemble
from corl_inspect.experiment import Experiment, read_experiment


def load_experiment(paths: str | Path | Sequence[str | Path], overrides: Sequence[str] = ()) -> Experiment:
    """Load one experiment file (or several, later ones overriding) plus `KEY=VALUE` overrides."""
    experiment = read_experiment(paths, overrides)
    assemble(experiment, num_envs=1)
    return experiment
