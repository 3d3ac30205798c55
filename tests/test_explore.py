import pytest

from dqnlab.agent.explore import epsilon
from dqnlab.config import ExploreConfig


def test_linear_schedule():
    cfg = ExploreConfig(schedule="linear", start=1.0, end=0.1, steps=100)
    assert epsilon(cfg, 0, 0, 0) == 1.0
    assert epsilon(cfg, 50, 0, 0) == pytest.approx(0.55)
    assert epsilon(cfg, 100, 0, 0) == pytest.approx(0.1)
    assert epsilon(cfg, 10_000, 0, 0) == pytest.approx(0.1)


def test_per_episode_schedule_with_floor():
    cfg = ExploreConfig(schedule="per_episode", start=1.0, end=0.05, decay=0.995)
    assert epsilon(cfg, 999, 0, 999) == 1.0
    assert epsilon(cfg, 0, 10, 0) == pytest.approx(0.995**10)
    assert epsilon(cfg, 0, 10_000, 0) == 0.05


def test_per_update_schedule_divides():
    # study 002: divided by 1.0005 after every minibatch
    cfg = ExploreConfig(schedule="per_update", start=1.0, end=0.01, decay=1 / 1.0005)
    assert epsilon(cfg, 0, 0, 2000) == pytest.approx(1.0005**-2000)
    assert epsilon(cfg, 0, 0, 10**6) == 0.01


def test_floor_above_start_is_rejected():
    with pytest.raises(ValueError, match="explore.end"):
        ExploreConfig(start=0.1, end=0.5)


def test_per_step_schedule_decays_from_the_first_env_step():
    # study 002's code: epsilon divided by 1.0003 after every env step, learning or not, floor 0.01
    cfg = ExploreConfig(schedule="per_step", start=1.0, end=0.01, decay=1 / 1.0003)
    assert epsilon(cfg, 0, 0, 0) == 1.0
    assert epsilon(cfg, 1000, 3, 0) == pytest.approx(1.0003**-1000)  # 0.741 before the first gradient step
    assert epsilon(cfg, 1000, 3, 0) == pytest.approx(0.7408, abs=1e-4)
    assert epsilon(cfg, 1000, 500, 999) == epsilon(cfg, 1000, 0, 0), "episodes and updates do not count"
    assert epsilon(cfg, 15_400, 0, 0) == 0.01  # 1.0003 ** -15,400 = 0.0098: floored
    assert epsilon(cfg, 15_300, 0, 0) == pytest.approx(1.0003**-15_300) and epsilon(cfg, 15_300, 0, 0) > 0.01
