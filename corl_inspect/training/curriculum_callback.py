"""The curricula as an RLlib callback on the algorithm (the trial's driver side).

At start, and whenever env runners are rebuilt, it pushes the current values to the envs of
every env runner; after each training iteration it updates each curriculum from the episodes
that iteration sampled, pushes the new values (so the next sampling uses them) and reports them
in the result under `curricula`. Its state goes into every checkpoint through `ExperimentPPO`.
"""
from __future__ import annotations

import math

from ray.rllib.callbacks.callbacks import RLlibCallback

from corl_inspect.training import rllib_env
from corl_inspect.training.curriculum import ParameterCurriculum


class CurriculumCallback(RLlibCallback):
    def __init__(self) -> None:
        super().__init__()
        self.curricula: dict[str, ParameterCurriculum] = {}
        self.steps_seen = 0

    def on_algorithm_init(self, *, algorithm, metrics_logger=None, **kwargs) -> None:
        experiment = algorithm.experiment  # set by ExperimentPPO.setup
        self.curricula = {name: ParameterCurriculum(spec, experiment.parameter(spec.parameter))
                          for name, spec in experiment.curricula.items()}
        self.push(algorithm)

    def push(self, algorithm) -> None:
        values = {c.spec.parameter: c.value for c in self.curricula.values()}
        if values:
            rllib_env.set_on_all_runners(algorithm, values)
            algorithm.config.env_config["parameters"] = values  # a rebuilt runner starts from them

    def on_env_runners_recreated(self, *, algorithm, **kwargs) -> None:
        self.push(algorithm)

    def on_train_result(self, *, algorithm, metrics_logger=None, result: dict, **kwargs) -> None:
        runners = result.get("env_runners", {})
        total = int(runners.get("num_env_steps_sampled_lifetime", 0))
        steps, self.steps_seen = total - self.steps_seen, total
        for name, curriculum in self.curricula.items():
            curriculum.update(steps, *episode_sum_and_count(runners, name))
        self.push(algorithm)
        result["curricula"] = {name: c.value for name, c in self.curricula.items()}

    def state(self) -> dict:
        return {"steps_seen": self.steps_seen, "curricula": {n: c.to_dict() for n, c in self.curricula.items()}}

    def restore(self, algorithm, state: dict) -> None:
        self.steps_seen = int(state["steps_seen"])
        for name, data in state["curricula"].items():
            if name in self.curricula:
                self.curricula[name] = ParameterCurriculum.from_dict(self.curricula[name].spec, data)
        self.push(algorithm)


def episode_sum_and_count(runners: dict, name: str) -> tuple[float, int]:
    """The sum and count of curriculum `name`'s metric over the episodes an iteration finished.

    An iteration in which no episode ended has none of them, or (RLlib reports a summed key with
    no values in the window as NaN) NaN: both mean 0 episodes.
    """
    total = float(runners.get("curriculum_sums", {}).get(name, 0.0))
    count = float(runners.get("curriculum_counts", {}).get(name, 0.0))
    if math.isnan(count) or math.isnan(total) or count <= 0:
        return 0.0, 0
    return total, int(count)
