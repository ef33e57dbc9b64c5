"""The `algorithm:` and `training:` sections of an experiment file (RLlib PPO, new API stack)."""
from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from corl_inspect.strict_model import Strict


class LogStdSchedule(Strict):
    """A cap on the policy's log-std (action units): `start` until `start_steps` env steps, then
    linear to `end` at `end_steps`, held after. Sampling then explores less and less, so that the
    trained policy's behaviour is its deterministic (mean) behaviour, which evaluation applies."""

    start: float = Field(description="cap before start_steps (log of an std, action units)")
    end: float = Field(description="cap from end_steps on")
    start_steps: int = Field(ge=0, description="env steps at which the cap starts to fall")
    end_steps: int = Field(gt=0, description="env steps at which it reaches `end`")

    @model_validator(mode="after")
    def _ordered(self):
        if self.start_steps >= self.end_steps:
            raise ValueError(f"start_steps ({self.start_steps}) must be below end_steps ({self.end_steps})")
        return self

    def cap_at(self, env_steps: int) -> float:
        """The cap after `env_steps` sampled env steps."""
        fraction = min(max((env_steps - self.start_steps) / (self.end_steps - self.start_steps), 0.0), 1.0)
        return self.start + fraction * (self.end - self.start)


class ImitationSpec(Strict):
    """A safety filter as the policy's teacher: on every training step where the filter would
    change the policy's command, the loss also pulls the policy's mean action toward the action
    of the command the filter would allow, `weight` x the squared distance (action units), averaged
    over all steps of the minibatch. The filter need not guard meanwhile (its shadow mode)."""

    filter: str = Field(description="key of the teaching filter in env.filters")
    weight: float = Field(gt=0, allow_inf_nan=False, description="weight of the imitation term in the loss")


class AlgorithmSpec(Strict):
    """PPO settings. `rllib` passes anything else through to the PPOConfig method of that
    name, e.g. `rllib: {training: {grad_clip: 0.5}}`, where RLlib itself checks it."""

    lr: float = Field(gt=0, description="learning rate")
    gamma: float = Field(gt=0, le=1, description="discount")
    lambda_: float = Field(alias="lambda", ge=0, le=1, description="GAE lambda")
    clip_param: float = Field(gt=0, description="PPO clip")
    vf_clip_param: float = Field(gt=0, description="value-function clip")
    kl_coeff: float = Field(ge=0, description="initial KL coefficient")
    kl_target: float = Field(gt=0, description="KL target")
    entropy_coeff: float = Field(ge=0, description="entropy bonus")
    train_batch_size: int = Field(gt=0, description="env steps per training iteration")
    minibatch_size: int = Field(gt=0, description="SGD minibatch, env steps")
    num_epochs: int = Field(gt=0, description="SGD passes over each batch")
    hidden: list[int] = Field(min_length=1, description="hidden layer sizes of actor and of critic")
    activation: Literal["tanh", "relu", "linear", "swish"]
    separate_critic: bool = Field(description="critic has its own network (not shared with the actor)")
    initial_log_std: float | None = Field(
        default=None, description="log of the policy's action std at the start (action units); none: RLlib's, about 0")
    free_log_std: bool = Field(default=False, description="log-std is one learned number per axis, not a network output")
    max_log_std: LogStdSchedule | None = Field(
        default=None, description="the largest log-std the policy may use, lowered over training; none: no cap")
    num_env_runners: int = Field(ge=0, description="remote sampling workers (0: sample in the trial's process)")
    num_envs_per_env_runner: int = Field(gt=0, description="vector-env copies per runner")
    connectors: Literal["lean", "rllib"] = Field(
        default="lean", description="sampling's connector pipelines: lean (one piece each way, bit-identical "
                                    "results) or rllib (RLlib's defaults)")
    env_runner: Literal["lean", "rllib"] = Field(
        default="lean", description="sampling's env runner: lean (RLlib's with its per-copy bookkeeping made lean, "
                                    "bit-identical results) or rllib (RLlib's SingleAgentEnvRunner)")
    imitation: ImitationSpec | None = Field(default=None, description="a filter that teaches the policy; none: PPO alone")
    rllib: dict[str, dict[str, Any]] = Field(default_factory=dict, description="PPOConfig method -> keyword arguments")

    @model_validator(mode="after")
    def _batches(self):
        if self.minibatch_size > self.train_batch_size:
            raise ValueError(f"minibatch_size ({self.minibatch_size}) exceeds train_batch_size ({self.train_batch_size})")
        return self


class CurriculumSpec(Strict):
    """Move one tunable env parameter by the mean of an episode metric, block by block.

    After each block of `block_steps` sampled env steps: mean of `metric` over the episodes
    that finished in it > `raise_above` -> value += step; < `lower_below` -> value -= step;
    clipped to [minimum, maximum]. Starts from the value in the env section. A negative step
    moves the value down as the metric rises.
    """

    parameter: str = Field(description="tunable env parameter, SECTION.NAME.PARAM, e.g. rewards.delta_v.weight")
    metric: str = Field(description="a key of the experiment's metrics")
    raise_above: float
    lower_below: float
    step: float = Field(description="the change per block above raise_above (back by as much below lower_below); "
                                    "negative: the value falls as the metric rises (a penalty's weight that grows "
                                    "more negative as the policy succeeds)")
    minimum: float
    maximum: float
    block_steps: int = Field(gt=0, description="env steps per block")

    @model_validator(mode="after")
    def _ordered(self):
        if self.minimum > self.maximum:
            raise ValueError(f"minimum ({self.minimum}) exceeds maximum ({self.maximum})")
        if self.lower_below > self.raise_above:
            raise ValueError(f"lower_below ({self.lower_below}) exceeds raise_above ({self.raise_above})")
        if not self.step or self.step != self.step:
            raise ValueError(f"step must be a number other than 0, got {self.step}")
        return self


class EvaluationSpec(Strict):
    """Deterministic policy on fixed, seeded initial conditions, every `every` iterations."""

    every: int = Field(ge=0, description="iterations between evaluations (0: never)")
    episodes: int = Field(gt=0)
    seed: int = Field(ge=0, description="seed of the evaluation starts (the same every time)")
    overrides: list[str] = Field(default_factory=list, description="KEY=VALUE changes for the evaluation env")
    confirm_episodes: int = Field(default=0, ge=0, description="when an evaluation meets training.stop_when: this "
                                  "many episodes more, from other starts (seed + 1), must meet it too before the seed "
                                  "stops (0: the evaluation alone decides)")


class Bound(Strict):
    """One side of a bar an in-training evaluation's mean must reach: exactly one of the two."""

    at_least: float | None = None
    at_most: float | None = None

    @model_validator(mode="after")
    def _one_side(self):
        if (self.at_least is None) == (self.at_most is None):
            raise ValueError("give exactly one of at_least and at_most")
        return self

    def met(self, value: float) -> bool:
        return value >= self.at_least if self.at_least is not None else value <= self.at_most


class TrainingSpec(Strict):
    timesteps: int = Field(gt=0, description="env steps per seed")
    seeds: list[int] = Field(min_length=1, description="each trained once: no seed twice")
    checkpoint_every: int = Field(gt=0, description="iterations between checkpoints (a final one is always kept)")
    keep_checkpoints: int = Field(gt=0, description="periodic checkpoints kept per seed")
    max_failures: int = Field(default=2, ge=0, description="times a seed whose process dies is restarted from its "
                              "last checkpoint before it is reported failed")
    evaluation: EvaluationSpec
    curricula: dict[str, CurriculumSpec] = Field(default_factory=dict, description="name -> curriculum")
    stop_when: dict[str, Bound] = Field(
        default_factory=dict, description="episode column or rate_<outcome> -> bound: a seed stops, finished, at the "
        "first in-training evaluation whose means meet every bound (none: at training.timesteps)")

    @model_validator(mode="after")
    def _confirms_a_bar(self):
        if self.evaluation.confirm_episodes and not self.stop_when:
            raise ValueError("evaluation.confirm_episodes confirms the bar of training.stop_when, which is not given: "
                             "give a stop_when, or confirm_episodes 0")
        return self

    @field_validator("seeds")
    @classmethod
    def _each_seed_once(cls, seeds: list[int]) -> list[int]:
        twice = sorted({s for s in seeds if seeds.count(s) > 1})
        if twice:
            raise ValueError(f"seed{'s' if len(twice) > 1 else ''} {', '.join(map(str, twice))} given more than once; "
                             "each seed is trained once")
        return seeds
