"""`ExperimentPPO`: RLlib's PPO plus what an experiment's `training:` section asks of a trial.

Each iteration: push the curricula's values to every env runner, train one PPO iteration,
update the curricula from the episodes just sampled, evaluate the deterministic policy on the
fixed evaluation starts when due, and report all of it. The curricula's state is saved in
every checkpoint (`curricula.json`) and restored with it, so a resumed seed continues with the
same values.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from ray.rllib.algorithms.ppo import PPO

from corl_inspect.load import evaluation_experiment, load_experiment
from corl_inspect.rollout import first_episodes
from corl_inspect.training import rllib_env
from corl_inspect.training.curriculum import ParameterCurriculum
from corl_inspect.training.policy import deterministic_policy
from corl_inspect.vector_env import make_env

CURRICULA_FILE = "curricula.json"


class ExperimentPPO(PPO):
    def setup(self, config) -> None:
        torch.set_num_threads(1)  # with in-process sampling, torch's threads fight the env for cores
        rllib_env.register()
        super().setup(config)
        self.experiment = load_experiment(config.env_config["experiment"])
        training = self.experiment.training
        probe = make_env(self.experiment, num_envs=1)
        self.curricula = {
            name: ParameterCurriculum(spec, probe.get_parameter(spec.parameter))
            for name, spec in (training.curricula.items() if training else ())
        }
        self.evaluation_experiment = evaluation_experiment(self.experiment) if training else None
        self._steps_seen = 0
        self._push_curricula()

    def _push_curricula(self) -> None:
        values = {c.spec.parameter: c.value for c in self.curricula.values()}
        if values:
            rllib_env.set_on_all_runners(self, values)
            self.config.env_config["parameters"] = values  # a rebuilt runner starts from them

    def step(self) -> dict:
        self._push_curricula()
        start = time.perf_counter()
        result = super().step()
        elapsed = time.perf_counter() - start
        runners = result.get("env_runners", {})
        steps_total = int(runners.get("num_env_steps_sampled_lifetime", 0))
        steps = steps_total - self._steps_seen
        self._steps_seen = steps_total
        for name, curriculum in self.curricula.items():
            curriculum.update(steps, runners.get("curriculum_sums", {}).get(name, 0.0),
                              int(runners.get("curriculum_counts", {}).get(name, 0)))
        result["env_steps_total"] = steps_total
        result["env_steps_per_s"] = steps / elapsed if elapsed > 0 else float("nan")
        result["curricula"] = {name: c.value for name, c in self.curricula.items()}
        every = self.experiment.training.evaluation.every if self.experiment.training else 0
        if every and self.iteration % every == 0:  # `iteration` counts from 0 before increment
            result["inspection_eval"] = self.evaluate_policy()
        return result

    def evaluate_policy(self) -> dict:
        """Means over the evaluation episodes (fixed seeded starts, deterministic policy)."""
        spec = self.experiment.training.evaluation
        episodes = first_episodes(self.evaluation_experiment, spec.episodes, spec.seed,
                                  deterministic_policy(self.get_module()))
        numeric = [k for k in episodes[0] if k not in ("copy", "outcome")]
        out = {k: float(np.mean([e[k] for e in episodes])) for k in numeric}
        for outcome in sorted({c.key for c in self.experiment.section("dones")}):
            out[f"rate_{outcome}"] = float(np.mean([e["outcome"] == outcome for e in episodes]))
        return out

    def save_checkpoint(self, checkpoint_dir: str) -> None:
        super().save_checkpoint(checkpoint_dir)
        state = {"steps_seen": self._steps_seen, "curricula": {n: c.to_dict() for n, c in self.curricula.items()}}
        (Path(checkpoint_dir) / CURRICULA_FILE).write_text(json.dumps(state, indent=1))

    def load_checkpoint(self, checkpoint_dir: str) -> None:
        super().load_checkpoint(checkpoint_dir)
        path = Path(checkpoint_dir) / CURRICULA_FILE
        if path.is_file():
            state = json.loads(path.read_text())
            self._steps_seen = int(state["steps_seen"])
            for name, data in state["curricula"].items():
                if name in self.curricula:
                    self.curricula[name] = ParameterCurriculum.from_dict(self.curricula[name].spec, data)
            self._push_curricula()
