"""The episode figure: laid out without overlap, the last action held to the end, and labelled by
what the env has (time or steps, light direction or none)."""
import matplotlib.pyplot as plt
import numpy as np

from corl_inspect import load_experiment
from tests.conftest import EXPERIMENTS


def test_the_episode_figure_is_laid_out_without_overlap():
    """Title inside the figure, no two panels' (labels included) boxes overlapping, the 3-D
    scene's z label clear of the panels, and the last action held to the end, not dropped to 0."""
    from corl_inspect.evaluation.episode_figure import draw_episode
    from corl_inspect.evaluation.episode_record import record_episodes

    experiment = load_experiment(EXPERIMENTS / "quickstart_rta.yaml", ["env.dones.timeout.steps=40"])
    rng = np.random.default_rng(0)
    record = record_episodes(experiment, lambda obs: rng.uniform(-0.3, 0.3, (len(obs), 3)), [0], 1000)[0]
    fig = draw_episode(record, "quickstart_rta, seed 0")
    renderer = fig.canvas.get_renderer()
    fig.draw(renderer)
    page = fig.bbox
    title = fig._suptitle.get_window_extent(renderer)
    assert page.x0 <= title.x0 and title.x1 <= page.x1 and page.y0 <= title.y0 and title.y1 <= page.y1
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]
    assert len(boxes) == 6  # the scene; inspected, position, velocity, action, rta
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (fig.axes[i].get_ylabel(), fig.axes[j].get_ylabel())
    for box in boxes:
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1
    action_lines = fig.axes[4].get_lines()
    assert fig.axes[4].get_ylabel() == "action" and len(action_lines) == 3
    for j, line in enumerate(action_lines):
        y = line.get_ydata()
        assert y[-1] == y[-2] == record.actions[-2, j] != 0.0
    # the filter's panel: the force it passed (solid) over the thrusters' (dashed), per axis, and
    # where they differ it says it intervened
    desired, passed = record.controls["rta"]["force"]
    rta_lines = fig.axes[5].get_lines()
    assert len(rta_lines) == 6 and "rta: force" in fig.axes[5].get_ylabel()
    np.testing.assert_array_equal(rta_lines[0].get_ydata(), passed[:, 0])
    np.testing.assert_array_equal(rta_lines[1].get_ydata(), desired[:, 0])
    np.testing.assert_array_equal(desired[1:], np.clip(record.actions[:-1], -1, 1))  # the thrusters' 1 N per unit
    changed = (desired != passed).any(axis=1)
    np.testing.assert_array_equal(changed[1:], record.interventions["rta"][1:])
    assert changed.any() and not changed.all()
    plt.close(fig)


def test_the_episode_figure_labels_steps_and_light_only_where_the_env_has_them():
    from corl_inspect.evaluation.episode_figure import draw_episode
    from corl_inspect.evaluation.episode_record import record_episodes

    data = load_experiment(EXPERIMENTS / "smoke.yaml").to_plain()
    del data["env"]["info"]["time"]  # no time: the figure counts steps
    del data["report"]["episode"]["light_direction"]
    data["metrics"] = {k: v for k, v in data["metrics"].items() if v["info"] != "time"}
    experiment = load_experiment(data)
    record = record_episodes(experiment, lambda obs: np.zeros((len(obs), 3)), [0], 7)[0]
    fig = draw_episode(record, "smoke")
    assert fig.axes[-1].get_xlabel() == "step" and "light" not in fig._suptitle.get_text()
    plt.close(fig)
