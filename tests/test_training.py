"""Training end to end on the smoke experiment: sweep, outputs, curriculum on the runners,
failure isolation, kill and resume. Ray starts once for the in-process tests."""
import csv
import json
import os
import re
import time

import pytest
import yaml

from corl_inspect import ExperimentError, load_experiment, make_env
from corl_inspect.cli import main
from tests.conftest import EXPERIMENTS

SMOKE = EXPERIMENTS / "smoke.yaml"


def read_progress(folder):
    with (folder / "progress.csv").open() as f:
        return list(csv.DictReader(f))


def test_sweep_of_two_seeds_writes_everything(smoke_run):
    run, lines, results = smoke_run
    assert [r.status for r in results] == ["TERMINATED", "TERMINATED"]
    rows = {}
    for seed in (0, 1):
        folder = run / f"seed_{seed}"
        progress = read_progress(folder)
        assert [int(r["iteration"]) for r in progress] == [1, 2]
        assert int(progress[-1]["env_steps"]) >= 480 and float(progress[-1]["env_steps_per_s"]) > 0
        assert progress[-1]["eval/inspected_fraction"] != "" and progress[-1]["train/delta_v"] != ""
        saved = yaml.safe_load((folder / "experiment.yaml").read_text())
        assert saved["training"]["seeds"] == [seed] and saved["name"] == "smoke"
        info = json.loads((folder / "run_info.json").read_text())
        assert len(info["git"]["commit"] or "") == 40
        checkpoints = sorted(folder.glob("checkpoint_*"))
        assert checkpoints and (checkpoints[-1] / "curricula.json").is_file()
        rows[seed] = progress[-1]
    assert rows[0]["train/return"] != rows[1]["train/return"]  # different seeds, different runs
    # the curriculum moved w down from 0.01 (inspected fraction below 0.8), 0.001 per 120-step block
    assert float(rows[0]["curriculum/delta_v_weight"]) == pytest.approx(0.01 - 0.001 * 4, abs=1e-9)
    assert "2 of 2 seed(s) finished" in lines[-1]
    log = (run / "train.log").read_text()  # every iteration's full line, in the run folder
    assert "smoke seed 1 | it    2" in log and "smoke seed 0: finished" in log
    assert re.search(r"smoke seed 1: trains in process \d+ on ", log)  # whom to look at with top or py-spy
    table = [line for line in lines if line.lstrip().startswith("seed ") and "of budget" in line]
    assert table, "no status table printed"  # not a terminal: plain tables, the last at the end


def test_curriculum_value_reaches_the_envs_of_every_runner(ray_session):
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    experiment = load_experiment(SMOKE, ["algorithm.num_env_runners=1"])
    algo = ExperimentPPO(config=ppo_config(experiment, seed=3))
    try:
        for _ in range(2):
            algo.train()
        value = algo.curriculum.curricula["delta_v_weight"].value
        assert value == pytest.approx(0.01 - 0.002 * 2)

        def read(runner):
            return None if runner.env is None else runner.env.unwrapped.get_parameter("rewards.delta_v.weight")

        seen = algo.env_runner_group.foreach_env_runner(read, local_env_runner=True)
        remote = [v for v in seen if v is not None]
        assert algo.env_runner_group.num_remote_env_runners() == 1 and len(remote) == 1
        assert remote[0] == pytest.approx(value)  # read from the env inside the remote runner
        # a rebuilt runner starts from the current value too
        assert algo.config.env_config["parameters"] == {"rewards.delta_v.weight": pytest.approx(value)}
    finally:
        algo.stop()


def test_log_std_cap_schedule_reaches_the_learner_and_every_runner(ray_session):
    from ray.rllib.core import DEFAULT_MODULE_ID

    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config

    experiment = load_experiment(SMOKE, ["algorithm.num_env_runners=1",
                                         "algorithm.max_log_std={start: 0.0, end: -4.0, start_steps: 0, end_steps: 960}"])
    algo = ExperimentPPO(config=ppo_config(experiment, seed=3))
    try:
        results = [algo.train() for _ in range(3)]
        steps_before_last = results[1]["env_steps_total"]
        expected = experiment.algorithm.max_log_std.cap_at(steps_before_last)
        assert -4.0 < expected < 0.0 and results[2]["log_std_cap"] == pytest.approx(expected)
        learner = [r.get() for r in algo.learner_group.foreach_learner(
            lambda l: float(l.module[DEFAULT_MODULE_ID].log_std_cap))]
        remote = algo.env_runner_group.foreach_env_runner(lambda r: float(r.module.log_std_cap), local_env_runner=False)
        assert learner == [pytest.approx(expected)] and remote == [pytest.approx(expected)]
    finally:
        algo.stop()


def _seed_whose_first_start(beyond: bool, x: float = 40.0):
    """A seed whose first reset puts some copy at position x > `x` m (or none)."""
    for seed in range(100):
        _, info = make_env(load_experiment(SMOKE), num_envs=4).reset(seed=seed)
        if (info["position"][:, 0] > x).any() == beyond:
            return seed
    raise AssertionError("no such seed")


def test_a_failing_seed_is_reported_and_the_other_finishes(ray_session, tmp_path):
    from corl_inspect.training.sweep import train

    bad, good = _seed_whose_first_start(True), _seed_whose_first_start(False)
    experiment = load_experiment(SMOKE, [
        f"training.seeds=[{bad}, {good}]", "plugins=[plugins.inspection, plugins.examples.fault_injection]",
        "training.evaluation.every=0",  # the evaluation env has the fault too, with starts of its own
        "env.sensors.fault={plugin: fail_on_first_start, axis: 0, above: 40.0}",
    ])
    lines = []
    results = {r.seed: r for r in train(experiment, tmp_path, printer=lines.append)}
    assert results[bad].status == "ERROR" and "injected fault" in results[bad].error
    assert results[bad].retries == 2  # training.max_failures: retried twice, failed three times, then reported
    assert results[good].status == "TERMINATED" and results[good].iterations == 2, results[good].error
    assert "1 of 2 seed(s) finished" in lines[-1] and "injected fault" in lines[-1]


def test_bad_input_is_refused_before_ray_starts(tmp_path, capsys):
    assert main(["train", str(SMOKE), "--set", "algorithm.lr=-1", "--output", str(tmp_path)]) == 2
    assert "algorithm.lr" in capsys.readouterr().err
    assert main(["train", str(SMOKE), "--set", "algorithm.rllib={training: {no_such_option: 1}}",
                 "--output", str(tmp_path)]) == 2
    assert "no_such_option" in capsys.readouterr().err
    assert main(["train", str(SMOKE), "--resume", "--output", str(tmp_path / "nowhere")]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    with pytest.raises(ExperimentError, match="curriculum follows a metric"):
        load_experiment(SMOKE, ["training.curricula.delta_v_weight.metric=fuel"])
    with pytest.raises(ExperimentError, match="cannot change this parameter"):
        load_experiment(SMOKE, ["training.curricula.delta_v_weight.parameter=rewards.delta_v.source"])
    assert not (tmp_path / "smoke").exists()


def test_old_checkpoints_go_only_once_a_newer_one_is_old_enough(tmp_path):
    from corl_inspect.run_folder import SeedFolder

    folders = []
    for i in range(5):
        f = tmp_path / f"checkpoint_{i:06d}"
        f.mkdir()
        folders.append(f)
    now = time.time()
    for i, f in enumerate(folders):  # checkpoints 0-2 are old, 3-4 brand new
        age = 1000 - 100 * i if i < 3 else 1
        os.utime(f, (now - age, now - age))
    deleted = SeedFolder(0, tmp_path).prune_checkpoints(keep=2)
    # 0 and 1 have an old-enough newer checkpoint (1 and 2); 2's newer ones (3, 4) are too young
    assert deleted == folders[:2] and all(f.exists() for f in folders[2:])
    assert SeedFolder(0, tmp_path).prune_checkpoints(keep=2, safe_age_s=0.0) == [folders[2]]


def _events(folder):
    """The events of a folder's TensorBoard files, read back from the TFRecord framing (length,
    crc, event, crc) with tensorboardX's protobuf."""
    import struct

    from tensorboardX.proto import event_pb2

    for path in sorted(folder.glob("events.out.tfevents.*")):
        data, at = path.read_bytes(), 0
        while at + 12 <= len(data):
            (length,) = struct.unpack("<Q", data[at:at + 8])
            yield event_pb2.Event.FromString(data[at + 12:at + 12 + length])
            at += 12 + length + 4


def _event_tags(folder) -> dict[str, list[tuple[int, float]]]:
    """Scalars of a folder's event files: tag -> [(step, value)]."""
    tags: dict[str, list[tuple[int, float]]] = {}
    for event in _events(folder):
        for value in event.summary.value:
            tags.setdefault(value.tag, []).append((event.step, value.simple_value))
    return tags


def _event_starts(folder) -> list[int]:
    """The purge steps of a folder's event files: TensorBoard drops earlier files' events from each on."""
    from tensorboardX.proto import event_pb2

    return [e.step for e in _events(folder)
            if e.HasField("session_log") and e.session_log.status == event_pb2.SessionLog.START]


def test_tensorboard_files_carry_curricula_and_metrics_by_name(smoke_run):
    run, _, _ = smoke_run
    folder = run / "seed_0"
    tags = _event_tags(folder)
    progress = read_progress(folder)
    for tag in ("curriculum/delta_v_weight", "train/return", "train/inspected_fraction", "train/delta_v",
                "eval/return", "eval/inspected_fraction", "eval/rate_success", "speed/env_steps_per_s"):
        assert tag in tags, sorted(tags)
    # the same numbers as progress.csv, over env steps
    assert [s for s, _ in tags["curriculum/delta_v_weight"]] == [int(r["env_steps"]) for r in progress]
    assert [round(v, 6) for _, v in tags["curriculum/delta_v_weight"]] == \
        [round(float(r["curriculum/delta_v_weight"]), 6) for r in progress]
    assert not any(t.startswith("ray/") for t in tags)


def test_stop_when_ends_a_seed_at_the_first_evaluation_at_the_bar(ray_session, tmp_path):
    """A bar the first evaluation meets (success rate at least 0: always) ends the seed there,
    finished, its final checkpoint marked so; one it never meets (inspected at least 2: never)
    leaves it to the budget; --resume of the stopped seed has nothing to do."""
    from corl_inspect.run_folder import RunFolder
    from corl_inspect.training.resume import plan_resume
    from corl_inspect.training.sweep import train

    always = load_experiment(SMOKE, ["training.timesteps=2400", "training.evaluation.every=2",
                                     "training.stop_when={rate_success: {at_least: 0.0}}"])
    lines = []
    result, = train(always, tmp_path / "always", printer=lines.append)
    assert result.status == "TERMINATED" and result.iterations == 2 and result.env_steps < 2400, result
    assert "at the bar of training.stop_when" in "\n".join(lines)
    seed = RunFolder(tmp_path / "always" / "smoke").seeds()[0]
    assert [int(r["iteration"]) for r in read_progress(seed.folder)] == [1, 2]
    assert seed.newest_complete()[1]["reached_bar"] is True
    start, = plan_resume(always, tmp_path / "always" / "smoke")
    assert start.done and "met training.stop_when" in start.line(2400)
    never = load_experiment(SMOKE, ["training.timesteps=720", "training.evaluation.every=2",
                                    "training.stop_when={inspected_fraction: {at_least: 2.0}}"])
    result, = train(never, tmp_path / "never", printer=lines.append)
    assert result.status == "TERMINATED" and result.env_steps >= 720 and result.iterations == 3
    # a grid whose base has no bar: the variant that sets one stops at it, the other at the budget
    base = load_experiment(SMOKE, ["training.timesteps=720", "training.evaluation.every=2"])
    results = train(base, tmp_path / "grid", printer=lines.append,
                    grid_options=["training.stop_when={},{rate_success: {at_least: 0.0}}"])
    assert sorted((r.iterations, r.at_bar, r.status) for r in results) == [(2, True, "TERMINATED"),
                                                                            (3, False, "TERMINATED")], results


def test_a_bar_met_is_confirmed_on_more_episodes_before_the_seed_stops(ray_session, monkeypatch):
    """With training.evaluation.confirm_episodes, an evaluation at the bar is followed by one on
    that many episodes from other starts (seed + 1): the seed stops only if that meets the bar too,
    and the confirmation's means are the row's confirm/ columns."""
    from corl_inspect.run_folder import progress_columns
    from corl_inspect.training.algorithm import ExperimentPPO
    from corl_inspect.training.ppo_config import ppo_config
    from corl_inspect.training.progress import row

    experiment = load_experiment(SMOKE, ["training.evaluation.every=1", "training.evaluation.confirm_episodes=5",
                                         "training.stop_when={rate_success: {at_least: 0.5}}"])
    names = progress_columns(experiment)
    assert names[-1] == "confirm/rate_timeout" and "confirm/inspected_fraction" in names
    assert not any(n.startswith("confirm/") for n in progress_columns(load_experiment(SMOKE)))
    algo = ExperimentPPO(config=ppo_config(experiment))
    calls = []

    def evaluate(episodes=None, seed=None):  # the quick one at the bar; its confirmation first not, then at it
        calls.append((episodes, seed))
        confirmed = len([c for c in calls if c[0]]) > 1
        return {"rate_success": 1.0 if episodes is None or confirmed else 0.0}

    monkeypatch.setattr(algo, "evaluate_policy", evaluate)
    try:
        first = algo.step()
        assert calls == [(None, None), (5, 8)] and first["reached_bar"] == 0 and first["finished"] == 0
        assert row({**first, "training_iteration": 1}, names)["confirm/rate_success"] == 0.0
        second = algo.step()
        assert calls[2:] == [(None, None), (5, 8)] and second["reached_bar"] == 1 and second["finished"] == 1
        third = algo.step()  # at the bar already: no more confirmations
        assert calls[4:] == [(None, None)] and third["reached_bar"] == 1 and "inspection_confirm" not in third
    finally:
        algo.stop()
    # the real thing: a confirmation on 3 episodes of seed 8, beside the 2 of seed 7
    real = ExperimentPPO(config=ppo_config(experiment))
    try:
        means = real.evaluate_policy(3, 8)
        assert set(means) >= {"inspected_fraction", "rate_success"}
    finally:
        real.stop()
    with pytest.raises(ExperimentError, match="confirms the bar of training.stop_when"):
        load_experiment(SMOKE, ["training.evaluation.confirm_episodes=5"])


def test_stop_when_names_what_it_may_read():
    with pytest.raises(ExperimentError, match="no such mean") as caught:
        load_experiment(SMOKE, ["training.stop_when={fuel: {at_most: 1.0}}"])
    assert "training.stop_when.fuel" in str(caught.value) and "rate_success" in str(caught.value)
    with pytest.raises(ExperimentError, match="exactly one of at_least and at_most"):
        load_experiment(SMOKE, ["training.stop_when={delta_v: {at_least: 1.0, at_most: 2.0}}"])
    with pytest.raises(ExperimentError, match="needs in-training evaluations"):
        load_experiment(SMOKE, ["training.stop_when={delta_v: {at_most: 2.0}}", "training.evaluation.every=0"])
