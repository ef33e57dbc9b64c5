"""`load_experiment`: read an experiment and check it completely, before anything runs.

Three layers of checks, each failing with one `ExperimentError` naming file and key: the
file's shape and each plugin's parameters (`experiment.read_experiment`), then the references
between plugins, by a dry assembly of one copy (`assembly.assemble`), which is dropped; last,
what the training and report sections name (curricula, evaluation overrides, the episode
figure's info keys and signals) against that assembly.
"""
from __future__ import annotations

from typing import Sequence

from corl_inspect.assembly import assemble
from corl_inspect.errors import ExperimentError
from corl_inspect.experiment import Experiment, Source, read_experiment
from corl_inspect.yaml_loader import Origins
from corl_inspect.pipeline import Pipeline


def load_experiment(paths: Source, overrides: Sequence[str] = (), origins: Origins | None = None) -> Experiment:
    """Load one experiment file (or several, later ones overriding) plus `KEY=VALUE` overrides;
    `paths` may be resolved content, with the `origins` of its keys."""
    experiment = read_experiment(paths, overrides, origins)
    pipeline = assemble(experiment, num_envs=1)
    if experiment.training is not None:
        _check_training(experiment, pipeline)
    _check_report(experiment, pipeline)
    return experiment


def _check_training(experiment: Experiment, pipeline: Pipeline) -> None:
    for name, curriculum in experiment.curricula.items():
        loc = ["training", "curricula", name]
        if curriculum.metric not in experiment.metrics:
            raise experiment.error([*loc, "metric"], "a curriculum follows a metric the experiment does not define",
                                   given=curriculum.metric, allowed=", ".join(experiment.metrics) or "none")
        try:
            pipeline.get_parameter(curriculum.parameter)
        except ExperimentError as exc:
            raise experiment.error([*loc, "parameter"], exc.problem, given=curriculum.parameter,
                                   allowed=exc.allowed) from None
    _check_stop_when(experiment)
    if experiment.evaluation_overrides:
        try:
            evaluation_experiment(experiment)
        except ExperimentError as exc:
            raise experiment.error(["training", "evaluation", "overrides"], f"the evaluation env is invalid: {exc}",
                                   given=list(experiment.evaluation_overrides)) from None


def _check_stop_when(experiment: Experiment) -> None:
    """The bar names what an in-training evaluation reports, and evaluations happen."""
    training = experiment.training
    allowed = [*experiment.episode_columns, *(f"rate_{o}" for o in dict.fromkeys(experiment.outcomes))]
    for name in training.stop_when:
        if name not in allowed:
            raise experiment.error(["training", "stop_when", name], "the in-training evaluation reports no such mean",
                                   given=name, allowed=", ".join(allowed))
    if training.stop_when and training.evaluation.every == 0:
        raise experiment.error(["training", "evaluation", "every"], "training.stop_when needs in-training "
                               "evaluations to stop at", given=0, allowed="at least 1")


def _check_report(experiment: Experiment, pipeline: Pipeline) -> None:
    """The episode figure draws info keys the env reports and signals it has."""
    for name in experiment.report.status:
        if name not in experiment.episode_columns:
            raise experiment.error(["report", "status"], "the status table shows an episode column the experiment "
                                   "does not have", given=name, allowed=", ".join(experiment.episode_columns))
    figure = experiment.report.episode
    if figure is None:
        return
    for key in ("position", "velocity", "progress", "light_direction"):
        name = getattr(figure, key)
        if name is not None and name not in experiment.info:
            raise experiment.error(["report", "episode", key], "the episode figure draws an info key that env.info "
                                   "does not define", given=name, allowed=", ".join(experiment.info) or "none")
    for key in ("points", "points_done"):
        ref = getattr(figure, key)
        if ref is None:
            continue
        source, _, field = ref.partition(".")
        if field not in pipeline.signal_spaces.get(source, {}):
            known = [f"{s}.{f}" for s, fields in pipeline.signal_spaces.items() for f in fields]
            raise experiment.error(["report", "episode", key], "the episode figure draws a signal the env does not "
                                   "have", given=ref, allowed=", ".join(known))


def evaluation_experiment(experiment: Experiment, extra: Sequence[str] = ()) -> Experiment:
    """The experiment as evaluation runs it: `training.evaluation.overrides` (e.g. delta-V weight
    0.1), then `extra` overrides, applied and checked."""
    evaluation = read_experiment(experiment.data, [*experiment.evaluation_overrides, *extra], experiment.origins)
    assemble(evaluation, num_envs=1)
    return evaluation
