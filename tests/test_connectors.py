"""The lean sampling connectors do RLlib's default pipelines' arithmetic: training with either is
bit-identical (weights and every logged number), with in-training evaluation, on several copies."""
import numpy as np
import pytest
import torch

from corl_inspect import load_experiment
from tests.conftest import EXPERIMENTS


def _train(connectors: str, iterations: int, env_runner: str = "lean"):
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.env_runner import EnvRunner
    from corl_inspect.training.ppo_config import ppo_config

    experiment = load_experiment(EXPERIMENTS / "smoke.yaml", [
        f"algorithm.connectors={connectors}", f"algorithm.env_runner={env_runner}",
        "algorithm.num_envs_per_env_runner=3", "training.evaluation.every=1"])
    torch.manual_seed(0)
    algo = ExperimentPPO(config=ppo_config(experiment, seed=5))
    assert type(algo.env_runner) is (EnvRunner if env_runner == "lean" else SingleAgentEnvRunner)
    try:
        results = [algo.train() for _ in range(iterations)]
        weights = {k: v.detach().numpy().copy() for k, v in algo.get_module().state_dict().items()}
    finally:
        algo.stop()
    return results, weights


TIMES = ("/config/", "/perf/", "/env_runners/sample", "per_s", "time", "throughput", "_s/", "timer", "per_sec", "_ms",
         "sec")  # words in the paths of timings, throughputs and the configuration, which differ


def _numbers(result, prefix=""):
    """Every float of a result dict that is not a time or a throughput, by its path."""
    out = {}
    for key, value in result.items():
        path = f"{prefix}/{key}"
        if isinstance(value, dict):
            out |= _numbers(value, path)
        elif isinstance(value, (int, float, np.floating)) and not any(word in path for word in TIMES):
            out[path] = float(value)
    return out


@pytest.mark.parametrize("connectors, env_runner", [("rllib", "lean"), ("lean", "rllib")])
def test_lean_and_default_sampling_train_bit_identically(ray_session, connectors, env_runner):
    """The lean connectors against RLlib's pipelines, and the lean env runner against RLlib's
    SingleAgentEnvRunner (each with the other part lean)."""
    lean_results, lean_weights = _train("lean", 3)
    rllib_results, rllib_weights = _train(connectors, 3, env_runner)
    assert lean_weights.keys() == rllib_weights.keys()
    for name in lean_weights:
        np.testing.assert_array_equal(lean_weights[name], rllib_weights[name], err_msg=name)
    for lean, default in zip(lean_results, rllib_results):
        a, b = _numbers(lean), _numbers(default)
        shared = sorted(set(a) & set(b))
        assert len(shared) > 20 and any("episode/" in k for k in shared)
        assert any("inspection_eval/" in k for k in shared)
        assert {k: a[k] for k in shared} == pytest.approx({k: b[k] for k in shared}, rel=0, abs=0, nan_ok=True)


@pytest.mark.parametrize("explore", [True, False])
def test_actions_are_rllibs_get_actions_to_the_bit(explore):
    """Exploring (a draw) and not (the mode), against RLlib's GetActions then TensorToNumpy, from
    the same torch seed."""
    from ray.rllib.connectors.common.tensor_to_numpy import TensorToNumpy
    from ray.rllib.connectors.module_to_env.get_actions import GetActions
    from ray.rllib.core.columns import Columns
    from ray.rllib.env.single_agent_episode import SingleAgentEpisode

    from corl_inspect.training.connectors import SampleActions

    inputs = torch.randn(5, 6, generator=torch.Generator().manual_seed(1))

    class Module:  # the distribution classes of the PPO module, which is all GetActions reads
        from ray.rllib.models.torch.torch_distributions import TorchDiagGaussian as _dist

        def get_exploration_action_dist_cls(self):
            return self._dist

        def get_inference_action_dist_cls(self):
            return self._dist

    episodes = [SingleAgentEpisode() for _ in range(5)]
    torch.manual_seed(3)
    ours = SampleActions()(rl_module=Module(), batch={Columns.ACTION_DIST_INPUTS: inputs.clone()}, episodes=episodes,
                           explore=explore)
    torch.manual_seed(3)
    batch = GetActions()(rl_module=Module(), batch={Columns.ACTION_DIST_INPUTS: inputs.clone()}, episodes=episodes,
                         explore=explore)
    theirs = TensorToNumpy()(rl_module=Module(), batch=batch, episodes=episodes)
    assert ours.keys() == theirs.keys() == {Columns.ACTION_DIST_INPUTS, Columns.ACTIONS, Columns.ACTION_LOGP}
    for key in ours:
        assert isinstance(ours[key], np.ndarray) and ours[key].dtype == theirs[key].dtype
        np.testing.assert_array_equal(ours[key], theirs[key])


def test_the_connectors_setting_is_checked():
    from corl_inspect import ExperimentError
    from corl_inspect.training.ppo_config import ppo_config

    with pytest.raises(ExperimentError, match="algorithm.connectors"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["algorithm.connectors=fast"])
    clipped = load_experiment(EXPERIMENTS / "smoke.yaml", ["algorithm.rllib={environment: {clip_actions: true}}"])
    with pytest.raises(ExperimentError, match=r"algorithm\.connectors: the lean sampling connectors do not clip_actions"):
        ppo_config(clipped)
    ppo_config(load_experiment(EXPERIMENTS / "smoke.yaml", ["algorithm.rllib={environment: {clip_actions: true}}",
                                                           "algorithm.connectors=rllib"]))


def test_a_non_finite_gradient_is_handled_by_rllibs_rule_with_one_check():
    """RLlib's own learner (its per-tensor checks on) and ours (one fused check) leave the same
    weights after the same gradients, finite or with a NaN and an inf in them."""
    from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner

    from corl_inspect.training.learner import PPOLearner, finite_gradients
    from corl_inspect.training.ppo_config import ppo_config
    from corl_inspect.training.rllib_env import create_env

    config = ppo_config(load_experiment(EXPERIMENTS / "smoke.yaml"))
    rllib = config.copy(copy_frozen=False).learners(learner_class=PPOTorchLearner).framework(
        torch_skip_nan_gradients=False)
    env = create_env(config.env_config)
    ours, theirs = config.build_learner(env=env), rllib.build_learner(env=env)
    assert isinstance(ours, PPOLearner) and type(theirs) is PPOTorchLearner
    theirs.module["default_policy"].load_state_dict(ours.module["default_policy"].state_dict())  # fresh Adam in both
    rng = torch.Generator().manual_seed(0)
    for poisoned in (False, True):
        grads = {pid: torch.randn(p.shape, generator=rng) for pid, p in ours._params.items()}
        if poisoned:
            first, second = list(grads)[:2]
            grads[first].view(-1)[3] = float("nan")
            grads[second].view(-1)[0] = float("inf")
            assert finite_gradients(grads) is not grads
        else:
            assert finite_gradients(grads) is grads
        ours.apply_gradients({pid: g.clone() for pid, g in grads.items()})
        theirs.apply_gradients({pid: g.clone() for pid, g in zip(theirs._params, grads.values())})  # in module order
        mine, rllibs = ours.module["default_policy"].state_dict(), theirs.module["default_policy"].state_dict()
        for name in mine:  # (nan_to_num makes an inf the largest float, which Adam may turn into an inf weight)
            torch.testing.assert_close(mine[name], rllibs[name], rtol=0, atol=0, equal_nan=True)


def test_the_env_runner_calls_on_episode_step_only_where_a_callback_listens():
    from ray.rllib.callbacks.callbacks import RLlibCallback

    from corl_inspect.training.callbacks import EpisodeMetrics
    from corl_inspect.training.curriculum_callback import CurriculumCallback
    from corl_inspect.training.env_runner import observes_steps

    class Listens(EpisodeMetrics):
        def on_episode_step(self, **kwargs):
            pass

    assert not observes_steps([EpisodeMetrics(), CurriculumCallback()], None)
    assert observes_steps([EpisodeMetrics(), Listens()], None)
    assert observes_steps([RLlibCallback()], [lambda **kwargs: None])


def test_a_callback_that_listens_to_every_step_is_still_called(ray_session):
    from ray.rllib.callbacks.callbacks import RLlibCallback

    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.callbacks import EpisodeMetrics
    from corl_inspect.training.curriculum_callback import CurriculumCallback
    from corl_inspect.training.ppo_config import ppo_config

    class CountSteps(RLlibCallback):
        def on_episode_step(self, *, metrics_logger=None, **kwargs):
            metrics_logger.log_value("steps_seen", 1, reduce="sum")

    config = ppo_config(load_experiment(EXPERIMENTS / "smoke.yaml"), seed=0).callbacks(
        [EpisodeMetrics, CurriculumCallback, CountSteps])
    algo = ExperimentPPO(config=config)
    try:
        result = algo.train()
    finally:
        algo.stop()
    sampled = result["env_runners"]["num_env_steps_sampled"]
    assert sampled > 0 and result["env_runners"]["steps_seen"] >= sampled  # (and once per copy at each restart)


def test_our_learner_trains_as_rllibs_own(ray_session):
    """Two iterations with our PPO learner (one fused NaN check, no off-policyness statistic, the
    loss statistics computed once per update) and
    with RLlib's PPOTorchLearner (its per-tensor checks on): the same weights to the bit, and
    the same learner statistics but the one ours skips."""
    from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner

    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    config = ppo_config(load_experiment(EXPERIMENTS / "smoke.yaml"), seed=0)
    rllib = config.copy(copy_frozen=False).learners(learner_class=PPOTorchLearner).framework(
        torch_skip_nan_gradients=False)
    weights, stats = [], []
    for chosen in (config, rllib):
        algo = ExperimentPPO(config=chosen)
        try:
            for _ in range(2):
                result = algo.train()
            weights.append(algo.get_module().state_dict())
            stats.append(result["learners"]["default_policy"])
        finally:
            algo.stop()
    assert weights[0].keys() == weights[1].keys()
    for name in weights[0]:
        torch.testing.assert_close(weights[0][name], weights[1][name], rtol=0, atol=0)
    skipped = "diff_num_grad_updates_vs_sampler_policy"
    assert skipped in stats[1] and skipped not in stats[0]
    assert {k: v for k, v in stats[1].items() if k != skipped}.keys() == stats[0].keys()
    # every statistic (ours computes the loss statistics once, from the last minibatch) but the
    # timers and the throughputs
    for key in stats[0]:
        if not any(part in key for part in ("time", "throughput")):
            assert np.array_equal(stats[0][key], stats[1][key], equal_nan=True), key
