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
