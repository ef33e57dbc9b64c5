"""`ExperimentPPO`: RLlib's PPO plus what an experiment's `training:` section asks of a trial.

The curricula run as an RLlib callback (`curriculum_callback.CurriculumCallback`); this class
adds what callbacks cannot: the callback's state in every checkpoint (`run_folder`'s trainer
state file) and its restoration, the sampling state that lets a resumed seed go on bit for bit
(`sampling_state`), the env-step count and speed of each iteration, and the in-training evaluation of
the deterministic policy on fixed, seeded starts, and the schedule of `algorithm.max_log_std`
(the cap on the policy's noise, set on the learner's and every env runner's module before each
iteration samples).
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import torch
from ray.rllib.algorithms.ppo import PPO
from ray.rllib.core import DEFAULT_MODULE_ID

from corl_inspect.load import evaluation_experiment
from corl_inspect.policy import deterministic_policy
from corl_inspect.rollout import first_episodes
from corl_inspect.saved_state import checkpoint_index, read_trainer_state, write_trainer_state
from corl_inspect.training import rllib_env, sampling_state
from corl_inspect.training.curriculum_callback import CurriculumCallback


class ExperimentPPO(PPO):
    def __init__(self, config=None, **kwargs) -> None:
        # a grid's trials carry different experiments: the PPO settings come from the one this trial
        # carries (the same as the sweep's outside a grid), so that algorithm.* keys vary too
        if isinstance(config, dict) and rllib_env.trial_key(config)[0]:
            from corl_inspect.training.ppo_config import ppo_config

            variant = ppo_config(rllib_env.experiment_of(config["env_config"]), seed=rllib_env.trial_key(config)[1])
            config = variant.environment(env_config=config["env_config"])
        super().__init__(config=config, **kwargs)

    @classmethod
    def default_resource_request(cls, config):
        """The CPUs Tune reserves for the trial: from the experiment it carries (a grid's variant or
        an experiment trained together may ask for more env runners than the sweep's)."""
        if isinstance(config, dict) and rllib_env.trial_key(config)[0]:
            from corl_inspect.training.ppo_config import ppo_config

            config = ppo_config(rllib_env.experiment_of(config["env_config"])).to_dict()
        return super().default_resource_request(config)

    def setup(self, config) -> None:
        torch.set_num_threads(1)  # with in-process sampling, torch's threads fight the env for cores
        rllib_env.register()
        # before RLlib's setup, whose end runs the callbacks' on_algorithm_init, which read it
        self.experiment = rllib_env.experiment_of(config.env_config)
        self.evaluation_experiment = evaluation_experiment(self.experiment) if self.experiment.training else None
        self._steps_before = 0  # env steps sampled before the current iteration
        self._not_bit_for_bit = ""  # after a resume that could not put the sampling state back: why
        self._reached_bar = False  # an in-training evaluation met training.stop_when
        super().setup(config)
        self._code = sampling_state.code_of(self)  # the sources this process imported, for its sampling states
        start = config.env_config.get(rllib_env.CONTINUE_FROM, {}).get(str(config.seed))
        # a resumed sweep: this seed goes on from its newest complete checkpoint on disk. On a retry
        # (the process died) Tune restores the trial's newest checkpoint after this; the starting one
        # may be pruned by then, and is then not needed.
        if start and Path(start).is_dir():
            self.continue_from(Path(start))

    def continue_from(self, checkpoint: Path) -> None:
        """Take up the run at `checkpoint` as if it had never stopped: weights, optimiser,
        curricula, env steps, iteration and wall time, and the checkpoint numbering (the next
        checkpoint is the one after it, in the same seed folder)."""
        self.restore(str(checkpoint))  # RLlib's state, then load_checkpoint's trainer state
        state = read_trainer_state(checkpoint)
        self._iteration = int(state.get("iteration", 0))
        self._timesteps_total = self._steps_before
        self._time_total = float(state.get("time_total_s", 0.0))

    @property
    def node(self) -> str:
        """This process's node: IP and the start of Ray's node ID (two nodes may share an IP)."""
        import ray

        context = ray.get_runtime_context()
        return f"{ray.util.get_node_ip_address()}/{context.get_node_id()[:8]}"

    @property
    def curriculum(self) -> CurriculumCallback:
        return next(c for c in self.callbacks if isinstance(c, CurriculumCallback))

    def step(self) -> dict:
        start = time.perf_counter()
        cap = self.apply_log_std_cap()
        result = super().step()
        elapsed = time.perf_counter() - start
        total = int(result.get("env_runners", {}).get("num_env_steps_sampled_lifetime", 0))
        result["env_steps_per_s"] = (total - self._steps_before) / elapsed if elapsed > 0 else 0.0
        self._steps_before = result["env_steps_total"] = total
        if cap is not None:
            result["log_std_cap"] = cap
        result["node"] = self.node  # where this iteration ran
        if self._not_bit_for_bit:  # the first iteration after a resume that could not be exact
            result["resumed_not_bit_for_bit"], self._not_bit_for_bit = self._not_bit_for_bit, ""
        every = self.experiment.training.evaluation.every if self.experiment.training else 0
        if every and (self.iteration + 1) % every == 0:  # `iteration` is incremented after step()
            result["inspection_eval"] = self.evaluate_policy()
            if not self._reached_bar and self.meets_bar(result["inspection_eval"]):
                self._reached_bar = self.confirms_bar(result)
        result["reached_bar"] = int(self._reached_bar)
        # Tune stops the trial at 1 (sweep.train): at this trial's own budget, or at its bar
        budget = self.experiment.training.timesteps if self.experiment.training else None
        result["finished"] = int(self._reached_bar or (budget is not None and total >= budget))
        return result

    def meets_bar(self, evaluation: dict) -> bool:
        """Whether an evaluation's means meet every bound of training.stop_when (never without one)."""
        bar = self.experiment.training.stop_when if self.experiment.training else {}
        return bool(bar) and all(bound.met(evaluation[name]) for name, bound in bar.items())

    def confirms_bar(self, result: dict) -> bool:
        """Whether the bar an evaluation met holds on `training.evaluation.confirm_episodes` more
        episodes from other starts (seed + 1), whose means go into the result (`confirm/` in
        progress.csv); without them, the evaluation's word stands."""
        spec = self.experiment.training.evaluation
        if not spec.confirm_episodes:
            return True
        result["inspection_confirm"] = self.evaluate_policy(spec.confirm_episodes, spec.seed + 1)
        return self.meets_bar(result["inspection_confirm"])

    def apply_log_std_cap(self) -> float | None:
        """Set the cap that the schedule gives at the env steps sampled so far on every copy of
        the module (the learner's and each env runner's); None without a schedule."""
        schedule = self.experiment.algorithm.max_log_std if self.experiment.algorithm else None
        if schedule is None:
            return None
        cap = schedule.cap_at(self._steps_before)
        self.learner_group.foreach_learner(lambda learner: learner.module[DEFAULT_MODULE_ID].log_std_cap.fill_(cap))
        # a local env runner beside remote ones holds no module
        self.env_runner_group.foreach_env_runner(
            lambda runner: runner.module is not None and runner.module.log_std_cap.fill_(cap))
        return cap

    def evaluate_policy(self, episodes: int | None = None, seed: int | None = None) -> dict:
        """Means over the evaluation episodes (fixed seeded starts, deterministic policy); by
        default `training.evaluation`'s number and seed."""
        spec = self.experiment.training.evaluation
        episodes = first_episodes(self.evaluation_experiment, episodes or spec.episodes,
                                  spec.seed if seed is None else seed, deterministic_policy(self.get_module()))
        out = {k: float(np.mean([e[k] for e in episodes])) for k in self.experiment.episode_columns}
        for outcome in sorted(set(self.experiment.outcomes)):
            out[f"rate_{outcome}"] = float(np.mean([e["outcome"] == outcome for e in episodes]))
        return out

    def save_checkpoint(self, checkpoint_dir: str) -> None:
        super().save_checkpoint(checkpoint_dir)
        write_trainer_state(checkpoint_dir, {**self.curriculum.state(), "steps_before": self._steps_before,
                                             "iteration": self.iteration, "time_total_s": self._time_total,
                                             "reached_bar": self._reached_bar, "kl_coeffs": self.kl_coeffs()})
        sampling_state.save(self, checkpoint_dir, self._code)  # the copies mid-episode and the random streams

    def load_checkpoint(self, checkpoint_dir: str) -> None:
        super().load_checkpoint(checkpoint_dir)
        # the next checkpoint follows the one loaded, whoever loads it (a resume, or Tune retrying a
        # trial whose process died), so that no checkpoint folder is written twice
        if self._storage is not None and re.fullmatch(r"checkpoint_\d+", Path(checkpoint_dir).name):
            self._storage.current_checkpoint_index = max(self._storage.current_checkpoint_index,
                                                         checkpoint_index(Path(checkpoint_dir)))
        # before the curricula push to its envs; why not, where it cannot (said in train.log)
        self._not_bit_for_bit = sampling_state.load(self, checkpoint_dir, self._code)
        state = read_trainer_state(checkpoint_dir)
        if state:
            self._steps_before = int(state.get("steps_before", 0))
            self._reached_bar = bool(state.get("reached_bar", False))
            self.curriculum.restore(self, state)
            if "kl_coeffs" in state:
                self.set_kl_coeffs(state["kl_coeffs"])

    def kl_coeffs(self) -> dict[str, float]:
        """PPO's adaptive KL coefficient per module, as the (first) learner holds it. RLlib's
        learner state leaves it out, so without this a restored run starts it again from
        `algorithm.kl_coeff`."""
        results = self.learner_group.foreach_learner(
            lambda learner: {str(m): float(v) for m, v in learner.curr_kl_coeffs_per_module.items()})
        return next(iter(results)).get()

    def set_kl_coeffs(self, coeffs: dict[str, float]) -> None:
        """Put the coefficients of `kl_coeffs` back on every learner (float32 to float and back
        is exact)."""
        def put(learner):
            for module_id, value in coeffs.items():
                learner.curr_kl_coeffs_per_module[module_id].data.fill_(value)
        self.learner_group.foreach_learner(put)
