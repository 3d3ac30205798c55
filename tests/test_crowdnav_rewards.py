"""The crowdnav reward's terms as options (``goal_reward``, ``collision_reward``, ``discomfort_distance_m``,
``discomfort_scale``, ``step_cost``): each changes the return of the same episodes by what it says, computed by
hand from how each episode ended; the defaults are the literature's values."""

from __future__ import annotations

import numpy as np
import pytest

from dqnlab.envs.crowdnav import CrowdNavEnv, planners
from dqnlab.envs.crowdnav.world import settings


def _played(planner: str, **options):
    out = planners.run_episodes(planner, 40, seed=4_242, batch=40, **options)
    return (np.array(out["returns"]), np.array(out["lengths"]), np.array(out["infos"]["success"]),
            np.array(out["infos"]["collision"]))


@pytest.mark.parametrize("planner", ["clairvoyant", "straight"])
def test_goal_collision_and_step_terms_move_each_return_by_what_they_say(planner):
    base, length, success, collision = _played(planner)
    assert success.any() if planner == "clairvoyant" else collision.any()
    alt, alt_length, *_ = _played(planner, goal_reward=2.5, collision_reward=-1.0, step_cost=0.01)
    np.testing.assert_array_equal(alt_length, length)  # the rewards do not change the world
    np.testing.assert_allclose(alt - base, 1.5 * success - 0.75 * collision - 0.01 * length, atol=1e-5)


def test_the_discomfort_term_reaches_as_far_and_weighs_as_much_as_asked():
    base, *_ = _played("straight", collision_reward=0.0)
    wide, *_ = _played("straight", collision_reward=0.0, discomfort_distance_m=1.0)
    heavy, *_ = _played("straight", collision_reward=0.0, discomfort_scale=1.0)
    off, *_ = _played("straight", collision_reward=0.0, discomfort_scale=0.0)
    assert (wide <= base + 1e-6).all() and (wide < base - 1e-3).any()  # more steps within 1 m than within 0.2 m
    np.testing.assert_allclose(heavy - off, 2 * (base - off), atol=1e-5)  # the penalty is linear in its scale
    assert (off >= base - 1e-6).all() and (off > base).any()


def test_defaults_are_the_literatures_and_study3_takes_none_of_them():
    s = settings()
    assert (s.goal_reward, s.collision_reward, s.discomfort_distance_m, s.discomfort_scale, s.step_cost) == (
        1.0, -0.25, 0.2, 0.5, 0.0)
    with pytest.raises(ValueError, match=r"step_cost = 0.1 is a term of reward_type = 'crowdnav'; reward_type = "
                                         r"'study3'.*has none"):
        CrowdNavEnv(scenario="room", reward_type="study3", step_cost=0.1)
    assert CrowdNavEnv(scenario="room", reward_type="study3", goal_reward=1.0).settings.reward_type == "study3"
