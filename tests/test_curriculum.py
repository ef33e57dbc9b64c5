"""The curriculum's rules on synthetic iteration results."""
import pytest

from corl_inspect.training.curriculum import ParameterCurriculum, next_value
from corl_inspect.training_schema import CurriculumSpec

SPEC = CurriculumSpec(parameter="rewards.delta_v.weight", metric="inspected_fraction", raise_above=0.9,
                      lower_below=0.8, step=0.00005, minimum=0.001, maximum=0.1, block_steps=1500)


def test_rule_up_down_hold():
    assert next_value(0.002, 0.95, SPEC) == pytest.approx(0.00205)
    assert next_value(0.002, 0.75, SPEC) == pytest.approx(0.00195)
    assert next_value(0.002, 0.85, SPEC) == 0.002
    assert next_value(0.002, 0.9, SPEC) == 0.002 and next_value(0.002, 0.8, SPEC) == 0.002  # strict
    assert next_value(0.002, None, SPEC) == 0.002 and next_value(0.002, float("nan"), SPEC) == 0.002


def test_a_negative_step_moves_the_value_down_as_the_metric_rises():
    """A penalty weight that grows (more negative) while the policy succeeds, and eases off when it fails."""
    spec = SPEC.model_copy(update={"parameter": "rewards.meddling.weight", "step": -0.01, "minimum": -0.5,
                                   "maximum": -0.1})
    assert next_value(-0.1, 0.95, spec) == pytest.approx(-0.11)
    assert next_value(-0.2, 0.75, spec) == pytest.approx(-0.19)
    assert next_value(-0.1, 0.75, spec) == -0.1 and next_value(-0.5, 0.95, spec) == -0.5  # within the bounds
    for bad in (0.0, float("nan")):
        with pytest.raises(ValueError, match="step must be a number other than 0"):
            CurriculumSpec.model_validate({**SPEC.model_dump(), "step": bad})


def test_bounds():
    assert next_value(0.001, 0.1, SPEC) == 0.001
    assert next_value(0.1, 1.0, SPEC) == 0.1
    assert next_value(0.09999, 1.0, SPEC) == 0.1


def test_blocks_are_counted_in_env_steps_not_iterations():
    small = ParameterCurriculum(SPEC, 0.001)
    for _ in range(6):  # 6 iterations of 500 steps = 2 blocks
        small.update(500, metric_sum=0.95 * 2, episodes=2)
    big = ParameterCurriculum(SPEC, 0.001)
    big.update(3000, metric_sum=0.95 * 12, episodes=12)  # one iteration of 3000 steps = 2 blocks
    assert small.value == pytest.approx(0.001 + 2 * 0.00005) == pytest.approx(big.value)
    assert small.state.blocks == big.state.blocks == 2


def test_episodes_carry_over_until_a_block_completes():
    c = ParameterCurriculum(SPEC, 0.01)
    c.update(1000, metric_sum=0.5, episodes=1)  # no block yet
    assert c.value == 0.01
    c.update(500, metric_sum=0.0, episodes=0)  # the block ends: mean 0.5 -> down
    assert c.value == pytest.approx(0.00995)
    c.update(1500, metric_sum=0.0, episodes=0)  # a block without finished episodes: hold
    assert c.value == pytest.approx(0.00995)


def test_state_round_trip():
    c = ParameterCurriculum(SPEC, 0.001)
    c.update(2000, 2.0, 2)
    again = ParameterCurriculum.from_dict(SPEC, c.to_dict())
    assert again.to_dict() == c.to_dict()
    assert again.update(1000, 1.9, 2) == c.update(1000, 1.9, 2)


def test_an_iteration_without_finished_episodes_counts_none():
    """RLlib reports summed keys with no values as NaN (or leaves them out): 0 episodes, and the
    curriculum goes on from there instead of the trial failing."""
    import math

    from corl_inspect.training.curriculum_callback import episode_sum_and_count

    nan = {"curriculum_sums": {"w": math.nan}, "curriculum_counts": {"w": math.nan}}
    assert episode_sum_and_count(nan, "w") == (0.0, 0)
    assert episode_sum_and_count({}, "w") == (0.0, 0)
    assert episode_sum_and_count({"curriculum_sums": {"w": 2.5}, "curriculum_counts": {"w": 3.0}}, "w") == (2.5, 3)
    curriculum = ParameterCurriculum(SPEC, 0.002)
    curriculum.update(1000, *episode_sum_and_count(nan, "w"))
    curriculum.update(600, 1.9, 2)  # the block completes with the later episodes
    assert curriculum.value == pytest.approx(0.00205)
