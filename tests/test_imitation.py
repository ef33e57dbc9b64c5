"""A safety filter as the policy's teacher (`algorithm.imitation`): the thrusters' inverse, the
target each step reports, its place in the learner's batch, the loss term, and bad settings."""
import textwrap

import numpy as np
import pytest
import torch

from corl_inspect import ExperimentError, load_experiment
from corl_inspect.plugin import BuildContext
from corl_inspect.vector_env import ExperimentVectorEnv
from plugins.inspection.actuators import Thrusters
from tests.conftest import EXPERIMENTS

RTA = EXPERIMENTS / "parts" / "rta.yaml"


def taught(tmp_path, shadow=True, weight=10.0, filter_key="rta", base="smoke.yaml"):
    path = tmp_path / "taught.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: taught
        extends: {EXPERIMENTS / base}
        env:
          filters: !include {RTA}
        algorithm:
          imitation: {{filter: {filter_key}, weight: {weight}}}
        """))
    return load_experiment(path, [f"env.filters.rta.shadow={str(shadow).lower()}"])


@pytest.mark.parametrize("shape", ["step", "ramp"])
def test_action_for_inverts_the_thrusters(shape):
    thrusters = Thrusters(Thrusters.Params(max_thrust=2.0, deadband=0.1, deadband_shape=shape), BuildContext(num_envs=1))
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (2000, 3))
    actions[np.abs(actions) < 0.1] = 0.0  # below the band a step deadband gives no force (any action does that)
    force = thrusters.act(actions)["force"]
    back = thrusters.action_for({"force": force})
    np.testing.assert_allclose(thrusters.act(back)["force"], force, atol=1e-12)  # the same force again
    if shape == "step":
        np.testing.assert_allclose(back, actions, atol=1e-12)
    # a force beyond the box maps to the box's edge
    assert thrusters.action_for({"force": np.array([[5.0, -5.0, 0.0]])}).tolist() == [[1.0, -1.0, 0.0]]


def test_each_step_reports_the_action_of_the_allowed_force_where_the_filter_would_change_it(tmp_path):
    experiment = taught(tmp_path)
    shadow = ExperimentVectorEnv(experiment, 32, seed=0, info="episode", teacher="rta")
    guarded = ExperimentVectorEnv(load_experiment(experiment.to_plain(), ["env.filters.rta.shadow=false"]), 32, seed=0)
    shadow.reset(seed=0)
    guarded.reset(seed=0)
    rng = np.random.default_rng(1)
    max_thrust = experiment.value_at(["env", "actuators", "thrusters", "max_thrust"])
    # first step, both at the same states with the same commands: the target is the force the
    # guarding filter sends, in action units
    actions = rng.normal(0.0, 0.5, (32, 3))
    _, _, _, _, info = shadow.step(actions)
    guarded.step(actions)
    assert info["imitation_active"].shape == (32, 3)
    active = info["imitation_active"].all(axis=1)  # the thrusters' three columns, taught together
    assert (info["imitation_active"].any(axis=1) == active).all()
    sent = guarded.pipeline.last_signals["rta"]["force"]
    assert 0 < active.sum() < 32
    np.testing.assert_allclose(info["imitation_target"][active], sent[active] / max_thrust, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(active, guarded.pipeline.last_signals["rta"]["intervened"])
    seen_active = 0
    for _ in range(60):  # then on, in the shadow env alone: taught exactly where the filter proposes a change
        actions = rng.normal(0.0, 0.5, (32, 3))
        _, _, _, _, info = shadow.step(actions)
        rta, active = shadow.pipeline.last_signals["rta"], info["imitation_active"].all(axis=1)
        running = info["episode_step"] > 0
        np.testing.assert_array_equal(active, (rta["proposed_correction"] > 0) & running)
        np.testing.assert_allclose(info["imitation_target"][active], rta["allowed_force"][active] / max_thrust,
                                   rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(info["imitation_target"][~active & running],
                                   np.clip(actions, -1, 1)[~active & running], atol=1e-6)
        seen_active += active.sum()
    assert seen_active > 0
    _, info = shadow.reset(seed=0)
    assert not info["imitation_active"].any()


def test_imitation_columns_line_up_with_the_actions():
    from ray.rllib.connectors.learner import AddOneTsToEpisodesAndTruncate
    from ray.rllib.env.single_agent_episode import SingleAgentEpisode

    from corl_inspect.training.imitation import ImitationColumns

    def infos(n):  # info i is what the step into observation i returned
        return [{"imitation_target": np.full(3, float(i)), "imitation_active": np.array([i % 2 == 1, False, i % 2 == 1])}
                for i in range(n)]

    ended = SingleAgentEpisode(observations=[np.zeros(2)] * 4, infos=infos(4), actions=[np.zeros(3)] * 3,
                               rewards=[0.0] * 3, terminated=True, len_lookback_buffer=0).to_numpy()
    # a chunk that goes on from an earlier one: its first observation is the lookback
    chunk = SingleAgentEpisode(observations=[np.zeros(2)] * 5, infos=infos(5), actions=[np.zeros(3)] * 4,
                               rewards=[0.0] * 4, len_lookback_buffer=1).to_numpy()
    shared = {}
    batch = AddOneTsToEpisodesAndTruncate()(rl_module=None, batch={}, episodes=[ended, chunk], shared_data=shared)
    batch = ImitationColumns()(rl_module=None, batch=batch, episodes=[ended, chunk], shared_data=shared)
    (ended_key, chunk_key) = list(batch["loss_mask"])
    # action t of an episode is taught by info t + 1; the artificial bootstrap step teaches nothing
    assert np.array(batch["imitation_target"][ended_key])[:, 0].tolist() == [1.0, 2.0, 3.0, 3.0]
    assert [bool(a[0]) for a in batch["imitation_active"][ended_key]] == [True, False, True, False]
    assert not any(a[1] for a in batch["imitation_active"][ended_key])
    assert np.array(batch["imitation_target"][chunk_key])[:, 0].tolist() == [2.0, 3.0, 4.0, 4.0]
    assert [bool(a[0]) for a in batch["imitation_active"][chunk_key]] == [False, True, False, False]
    assert all(len(batch[c][k]) == len(batch["loss_mask"][k]) for c in ("imitation_target", "imitation_active")
               for k in (ended_key, chunk_key))


def test_imitation_loss_is_the_weighted_mean_of_the_squared_gap_on_taught_steps():
    from corl_inspect.training.imitation import imitation_loss
    from corl_inspect.training.learner import masked_mean

    rng = np.random.default_rng(2)
    mu, log_std, target = rng.normal(size=(6, 3)), rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    active = rng.uniform(size=(6, 3)) < 0.5
    active[1] = False
    valid = np.array([True, True, True, False, True, True])  # the loss mask drops row 3
    batch = {"imitation_target": torch.tensor(target), "imitation_active": torch.tensor(active)}
    inputs = torch.tensor(np.concatenate([mu, log_std], axis=1))
    loss, share = imitation_loss(inputs, batch, 2.5, masked_mean(torch.tensor(valid)))
    rows = [i for i in range(6) if valid[i]]
    expected = 2.5 * sum(sum((mu[i, j] - target[i, j]) ** 2 for j in range(3) if active[i, j]) for i in rows) / 5
    assert float(loss) == pytest.approx(expected, rel=1e-12)
    assert float(share) == pytest.approx(sum(active[i].any() for i in rows) / 5)


def test_training_with_a_teacher_logs_its_term_and_changes_the_update(tmp_path):
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    def first_update(experiment, check_rows=False):
        torch.manual_seed(0)
        algo = ExperimentPPO(config=ppo_config(experiment, seed=5))
        try:
            result = algo.train()
            weights = {k: v.detach().numpy().copy() for k, v in algo.get_module().state_dict().items()}
            if check_rows:  # episodes as the runner hands them over (chunks, autoresets, 4 copies)
                episodes = algo.env_runner.sample(num_timesteps=400, explore=True)
                assert any(e.t_started > 0 for e in episodes) and any(e.is_done for e in episodes)
                for e in episodes:  # the info ImitationColumns reads for action i is that of env step i + 1
                    steps = [info["episode_step"] for info in e.get_infos(slice(1, len(e) + 1))]
                    assert steps == list(range(e.t_started + 1, e.t_started + len(e) + 1))
        finally:
            algo.stop()
        return result, weights

    with_teacher = taught(tmp_path, weight=5.0)
    plain = load_experiment(with_teacher.to_plain(), ["algorithm.imitation=null"])
    result, weights = first_update(with_teacher, check_rows=True)
    result_plain, weights_plain = first_update(plain)
    learner = result["learners"]["default_policy"]
    assert learner["imitation_loss"] > 0 and 0 < learner["imitation_active"] <= 1
    assert "imitation_loss" not in result_plain["learners"]["default_policy"]
    # the same samples (the teacher only adds to info), a different update
    assert result["env_runners"]["num_env_steps_sampled"] == result_plain["env_runners"]["num_env_steps_sampled"]
    assert any(not np.array_equal(weights[k], weights_plain[k]) for k in weights)


PLAIN_THRUSTERS = """
    from corl_inspect.plugin import Actuator
    from plugins.inspection.actuators import Thrusters

    class PlainThrusters(Thrusters):
        # the thrusters without their inverse
        name = "plain_thrusters"
        action_for = Actuator.action_for

    PLUGINS = (PlainThrusters,)
"""


def test_a_teacher_needs_actuators_that_invert_and_no_second_filter_on_its_controls(tmp_path, monkeypatch):
    from corl_inspect.training.ppo_config import ppo_config
    from tests.test_filter_stage import HALF_THRUST

    (tmp_path / "plain_thrusters.py").write_text(textwrap.dedent(PLAIN_THRUSTERS))
    (tmp_path / "clip_filter.py").write_text(textwrap.dedent(HALF_THRUST))
    monkeypatch.syspath_prepend(str(tmp_path))
    base = taught(tmp_path).to_plain()
    base["plugins"] = [*base["plugins"], "plain_thrusters", "clip_filter"]
    plain = load_experiment(base, ["env.actuators.thrusters.plugin=plain_thrusters"])
    with pytest.raises(ExperimentError, match=r"algorithm\.imitation\.filter[\s\S]*no action_for"):
        ppo_config(plain)
    from corl_inspect.rollout import checked_steps  # what `corl-inspect check` runs: the same refusal, no Ray

    with pytest.raises(ExperimentError, match=r"algorithm\.imitation\.filter[\s\S]*no action_for"):
        checked_steps(plain)
    assert checked_steps(taught(tmp_path)) == 30  # a teacher that works runs its steps there
    chained = load_experiment(base, ["env.filters.clip={plugin: clip_control, control: thrusters.force, limit: 0.5}"])
    with pytest.raises(ExperimentError, match="guard the same controls"):
        ppo_config(chained)
    mute = load_experiment(base, ["env.filters={clip: {plugin: clip_control, control: thrusters.force, limit: 0.5}}",
                                  "algorithm.imitation.filter=clip"])
    with pytest.raises(ExperimentError, match="does not say what it would allow"):
        ppo_config(mute)


def test_a_teacher_must_be_a_filter_that_says_what_it_allows(tmp_path):
    with pytest.raises(ExperimentError) as err:
        from corl_inspect.training.ppo_config import ppo_config
        ppo_config(taught(tmp_path, filter_key="guard"))
    text = str(err.value)
    assert "algorithm.imitation.filter" in text and "taught.yaml" in text and "'guard'" in text and "rta" in text
    with pytest.raises(ExperimentError, match="greater than 0"):
        taught(tmp_path, weight=0.0)
