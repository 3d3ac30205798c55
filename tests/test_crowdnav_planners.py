"""The CrowdNav reference planners: each on a few episodes, the clairvoyant's future against what happens, and
``planners.evaluate`` against dqnlab's own evaluator on the same test seeds."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

from dqnlab.envs.crowdnav import planners
from dqnlab.envs.crowdnav.world import CrowdWorld, settings


def test_test_seed_is_dqnlab_evals():
    from dqnlab.training.evaluate import eval_seed

    assert planners.TEST_SEED == eval_seed(0, 999)


def test_straight_reaches_the_goal_in_an_empty_world():
    r = planners.evaluate("straight", episodes=3, num_pedestrians=0)
    assert r["success_rate"] == 1.0 and r["episodes"] == 3
    # 8 m at 1 m/s, done once the centre is within 0.3 m of the goal: 31 steps of 0.25 s
    assert r["mean_time_to_goal_s"] == pytest.approx(7.75)
    assert r["mean_path_length_m"] == pytest.approx(7.75)


def test_stand_stops_where_it_can_and_circles_where_it_cannot():
    r = planners.evaluate("stand", episodes=2, num_pedestrians=0, slow_down=True)
    assert r["timeout_rate"] == 1.0 and r["mean_path_length_m"] == 0.0
    out = planners.run_episodes("stand", episodes=2, num_pedestrians=0)
    assert all(out["infos"]["timeout"]) and out["lengths"] == [100, 100]


def test_clairvoyant_knows_the_future_exactly():
    s = settings(scenario="room", num_pedestrians=6, lidar_noise_m=0.05, time_limit_s=30.0)  # generator draws:
    # new goals and LIDAR noise
    n = 3
    world = CrowdWorld(s, n)
    rngs = [seeding.np_random(100 + j)[0] for j in range(n)]
    for j, g in enumerate(rngs):
        world.reset_world(j, g)
    world.observe(rngs)
    planner = planners.make("clairvoyant", s)
    planner.start(world, rngs)
    running = np.ones(n, dtype=bool)
    steps = 0
    while running.any() and steps < 40:
        _, term, trunc = world.step(planner.act(world), running, rngs)
        world.observe(rngs)
        steps += 1
        idx = np.minimum(world.steps, planner.future.shape[1] - 1)
        np.testing.assert_array_equal(planner.future[np.arange(n), idx][running], world.ped[running])
        running &= ~(term | trunc)
    assert steps == 40


def test_searching_planners_beat_straight():
    straight = planners.evaluate("straight", episodes=12)
    clair = planners.evaluate("clairvoyant", episodes=12)
    mpc = planners.evaluate("cv-mpc", episodes=12)
    assert straight["collision_rate"] >= 0.8  # the crowd meets in the middle, where the straight line goes
    assert clair["success_rate"] >= 0.85 and clair["collision_rate"] <= 0.15
    assert mpc["success_rate"] >= straight["success_rate"] + 0.4


def test_clairvoyant_on_orca_square_crossing_beats_straight():
    kw = {"scenario": "square_crossing", "pedestrian_model": "orca"}
    clair = planners.evaluate("clairvoyant", episodes=12, **kw)
    straight = planners.evaluate("straight", episodes=12, **kw)
    assert clair["success_rate"] > straight["success_rate"] and clair["collision_rate"] <= 0.2


def test_evaluate_matches_dqnlabs_evaluator():
    from dqnlab.config import load_config
    from dqnlab.training.evaluate import Evaluator, eval_seed

    cfg = load_config("crowdnav")
    evaluator = Evaluator(cfg.env, 20)  # 16 copies: two rounds, the second cut short
    world = evaluator.envs.unwrapped.world
    try:
        result = evaluator.run(lambda obs: planners.straight_actions(world), eval_seed(cfg.seed, 999))
    finally:
        evaluator.close()
    mine = planners.run_episodes("straight", episodes=20, batch=7, **cfg.env.kwargs)
    assert mine["lengths"] == result.lengths
    for key in ("success", "collision", "timeout", "time", "path_length"):
        assert mine["infos"][key] == pytest.approx(result.infos[key]), key
    np.testing.assert_allclose(mine["returns"], result.returns, atol=1e-4)
    assert planners.evaluate("straight", episodes=20, **cfg.env.kwargs)["collision_rate"] == \
        result.crowd["collision_rate"]


def test_bad_planner_arguments_are_refused_in_words():
    with pytest.raises(ValueError, match="planner = 'astar': allowed are 'clairvoyant', 'cv-mpc'"):
        planners.evaluate("astar", episodes=1)
    with pytest.raises(ValueError, match="robot_visible = True"):
        planners.evaluate("clairvoyant", episodes=1, robot_visible=True)
    with pytest.raises(ValueError, match="margin_m = -1"):
        planners.evaluate("cv-mpc", episodes=1, planner_options={"margin_m": -1})
    with pytest.raises(ValueError, match="unknown options speed"):
        planners.evaluate("clairvoyant", episodes=1, planner_options={"speed": 1})
    with pytest.raises(ValueError, match="takes no options"):
        planners.evaluate("straight", episodes=1, planner_options={"margin_m": 0.1})
    with pytest.raises(ValueError, match="episodes = 0"):
        planners.evaluate("straight", episodes=0)


def test_a_sensing_range_hides_the_pedestrians_beyond_it():
    """Out of range means out of the search: a range past the arena changes nothing, a range of 0 leaves the
    planner blind (it then drives as `straight` does, into the crowd), and a LIDAR-sized range sits between."""
    full = planners.evaluate("clairvoyant", episodes=20)
    assert planners.evaluate("clairvoyant", episodes=20, planner_options={"sensing_range_m": 50.0}) == full
    blind = planners.evaluate("clairvoyant", episodes=20, planner_options={"sensing_range_m": 0.0})
    straight = planners.evaluate("straight", episodes=20)
    assert blind["collision_rate"] == straight["collision_rate"] >= 0.9
    near = planners.evaluate("cv-mpc", episodes=20, planner_options={"sensing_range_m": 3.5})
    assert near["collision_rate"] < blind["collision_rate"]
    with pytest.raises(ValueError, match="sensing_range_m = -1"):
        planners.evaluate("cv-mpc", episodes=1, planner_options={"sensing_range_m": -1})
