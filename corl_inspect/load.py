"""`load_experiment`: read an experiment and check it completely, before anything runs.

Three layers of checks, each failing with one `ExperimentError` naming file and key: the
file's shape and each plugin's parameters (`experiment.read_experiment`), then the references
between plugins, by a dry assembly of one copy (`assembly.assemble`), which is dropped.
"""
from __future__ import annotations

from typing import Sequence

from corl_inspect.assembly import assemble
from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment, Source, read_experiment


def load_experiment(paths: Source, overrides: Sequence[str] = ()) -> Experiment:
    """Load one experiment file (or several, later ones overriding) plus `KEY=VALUE` overrides."""
    experiment = read_experiment(paths, overrides)
    pipeline = assemble(experiment, num_envs=1)
    if experiment.training is not None:
        _check_training(experiment, pipeline)
    return experiment


def _check_training(experiment: Experiment, pipeline) -> None:
    training = experiment.training
    for name, curriculum in training.curricula.items():
        loc = ["training", "curricula", name]
        if curriculum.metric not in experiment.metrics:
            raise experiment.error([*loc, "metric"], "a curriculum follows a metric the experiment does not define",
                                   given=curriculum.metric, allowed=", ".join(experiment.metrics) or "none")
        try:
            pipeline.get_parameter(curriculum.parameter)
        except ExperimentError as exc:
            raise experiment.error([*loc, "parameter"], exc.problem, given=curriculum.parameter,
                                   allowed=exc.allowed) from None
    if training.evaluation.overrides:
        try:
            evaluation_experiment(experiment)
        except ExperimentError as exc:
            raise experiment.error(["training", "evaluation", "overrides"], f"the evaluation env is invalid: {exc}",
                                   given=training.evaluation.overrides) from None


def evaluation_experiment(experiment: Experiment) -> Experiment:
    """The experiment with its `training.evaluation.overrides` applied (e.g. delta-V weight 0.1)."""
    overrides = experiment.training.evaluation.overrides if experiment.training else ()
    evaluation = read_experiment(experiment.data, overrides)
    assemble(evaluation, num_envs=1)
    return evaluation
