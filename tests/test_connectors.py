"""The lean sampling connectors do RLlib's default pipelines' arithmetic: training with either is
bit-identical (weights and every logged number), with in-training evaluation, on several copies."""
import numpy as np
import pytest
import torch

from corl_inspect import load_experiment
from tests.conftest import EXPERIMENTS


def _train(connectors: str, iterations: int):
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    experiment = load_experiment(EXPERIMENTS / "smoke.yaml", [
        f"algorithm.connectors={connectors}", "algorithm.num_envs_per_env_runner=3",
        "training.evaluation.every=1"])
    torch.manual_seed(0)
    algo = ExperimentPPO(config=ppo_config(experiment, seed=5))
    from corl_inspect.training.env_runner import EnvRunner

    assert isinstance(algo.env_runner, EnvRunner)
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


def test_lean_and_default_connectors_train_bit_identically(ray_session):
    lean_results, lean_weights = _train("lean", 3)
    rllib_results, rllib_weights = _train("rllib", 3)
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

    with pytest.raises(ExperimentError, match="algorithm.connectors"):
        load_experiment(EXPERIMENTS / "smoke.yaml", ["algorithm.connectors=fast"])


def test_non_finite_weights_end_the_seed_with_an_error_naming_the_iteration(ray_session):
    """RLlib's per-gradient NaN checks are off (torch_skip_nan_gradients); the trial checks the
    weights after each update instead."""
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    algo = ExperimentPPO(config=ppo_config(load_experiment(EXPERIMENTS / "smoke.yaml"), seed=0))
    try:
        algo.train()

        def poison(learner):
            with torch.no_grad():
                next(learner.module["default_policy"].parameters()).view(-1)[0] = float("nan")

        algo.learner_group.foreach_learner(poison)
        with pytest.raises(FloatingPointError, match=r"iteration 2: the policy's weights are not finite after the "
                                                     r"update \(.*\): a gradient was NaN or inf"):
            algo.step()
    finally:
        algo.stop()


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
