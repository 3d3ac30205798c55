"""CrowdNav's ``mask_wall_turns``: the turn rates that would drive the robot into a wall or obstacle are illegal,
as info["action_mask"] and action_masks() of the single and the vector env; a run reads them."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.config import EnvConfig
from dqnlab.envs.crowdnav.masks import horizon_steps, wall_turn_mask
from dqnlab.envs.crowdnav.vector import CrowdNavVectorEnv
from dqnlab.envs.masks import probe

ENV_ID = "dqnlab/CrowdNav-v0"
ROOM = {"scenario": "room", "num_pedestrians": 0}


def _near_wall(env, x: float, heading: float) -> None:
    """Put the single env's robot at (x, 0) with ``heading``, its goal far off (so no step reaches it)."""
    world = env.unwrapped.world
    world.robot[0] = (x, 0.0)
    world.heading[0] = heading
    world.goal[0] = (-4.0, 4.0)
    world.boxes[0] = 100.0  # the obstacles out of the way (their edges too)
    world.seg_a[0, 4:] = 100.0


def test_the_default_horizon_is_a_full_circle():
    env = gym.make(ENV_ID, mask_wall_turns=True, **ROOM)
    assert horizon_steps(env.unwrapped.settings, None) == 26  # 2 pi / (1 rad/s * 0.25 s) = 25.1
    assert horizon_steps(env.unwrapped.settings, 3) == 3
    with pytest.raises(ValueError, match="mask_horizon_steps = 0"):
        gym.make(ENV_ID, mask_wall_turns=True, mask_horizon_steps=0, **ROOM)


def test_facing_a_wall_going_straight_is_illegal_and_legal_turns_do_not_hit():
    env = gym.make(ENV_ID, mask_wall_turns=True, **ROOM)
    env.reset(seed=0)
    half = env.unwrapped.settings.room_size_m / 2
    _near_wall(env, half - 0.3 - 0.5, 0.0)  # 0.5 m from the wall at x = +5, facing it
    mask = env.unwrapped.action_masks()
    assert mask.shape == (21,) and mask.any()
    assert not mask[10], "straight ahead hits the wall within a full circle's 26 steps (1.3 m)"
    assert mask[0] and mask[20], "the tightest turns (radius 0.2 m) stay clear"
    for a in range(21):  # every legal action, held for the horizon, really stays off the wall
        trial = copy.deepcopy(env.unwrapped)
        for _ in range(26):
            _, _, term, _, info = trial.step(a)
            if not mask[a]:
                break
            assert not info["collision"], f"legal action {a} hit the wall"
            assert not term


def test_at_least_one_action_stays_legal_when_all_would_hit():
    env = gym.make(ENV_ID, mask_wall_turns=True, **ROOM)
    env.reset(seed=0)
    half = env.unwrapped.settings.room_size_m / 2
    _near_wall(env, half - 0.3 - 0.15, 0.0)  # 15 cm from touching, facing it: every path hits, the turns later
    mask = env.unwrapped.action_masks()
    assert 0 < mask.sum() < 21
    assert mask[0] and mask[20] and not mask[10], "the tightest turns hit last; they stay legal"


def test_a_robot_acting_among_legal_actions_never_hits_a_wall():
    """Random legal actions, no pedestrians: no wall or obstacle collision in 8 worlds x 600 steps; random
    actions without the mask hit something in most episodes."""
    rng = np.random.default_rng(0)
    for masked in (True, False):
        env = CrowdNavVectorEnv(num_envs=8, mask_wall_turns=masked, **ROOM)
        _, info = env.reset(seed=1)
        collisions = 0
        for _ in range(600):
            if masked:
                m = info["action_mask"]
                actions = np.array([rng.choice(np.flatnonzero(row)) for row in m])
            else:
                actions = rng.integers(0, 21, 8)
            _, _, term, trunc, info = env.step(actions)
            collisions += int(info["collision"][term].sum())
        if masked:
            assert collisions == 0
        else:
            assert collisions >= 10


def test_the_vector_env_gives_the_single_envs_masks():
    vec = CrowdNavVectorEnv(num_envs=3, mask_wall_turns=True, scenario="room")
    singles = [gym.make(ENV_ID, mask_wall_turns=True, scenario="room") for _ in range(3)]
    _, infos = vec.reset(seed=5)
    single_infos = [e.reset(seed=5 + i)[1] for i, e in enumerate(singles)]
    rng = np.random.default_rng(2)
    for _ in range(40):
        assert infos["action_mask"].shape == (3, 21) and infos["_action_mask"].all()
        np.testing.assert_array_equal(infos["action_mask"], vec.action_masks())
        np.testing.assert_array_equal(infos["action_mask"], np.stack([i["action_mask"] for i in single_infos]))
        np.testing.assert_array_equal(single_infos[0]["action_mask"], singles[0].unwrapped.action_masks())
        actions = np.array([rng.choice(np.flatnonzero(row)) for row in infos["action_mask"]])
        _, _, term, trunc, infos = vec.step(actions)
        for i, e in enumerate(singles):
            if term[i] or trunc[i]:
                return  # the vector env resets on the next step; the comparison so far is the test
            single_infos[i] = e.step(actions[i])[4]


def test_without_the_option_no_masks_and_circle_crossing_allows_everything():
    env = gym.make(ENV_ID, scenario="room")
    _, info = env.reset(seed=0)
    assert "action_mask" not in info and not hasattr(env.unwrapped, "action_masks")
    cfg = EnvConfig(id=ENV_ID, kwargs={"scenario": "room"}, num_envs=2)
    vec = CrowdNavVectorEnv(num_envs=2, scenario="room")
    assert probe(cfg, vec) is None
    masked_cfg = EnvConfig(id=ENV_ID, kwargs={"scenario": "room", "mask_wall_turns": True}, num_envs=2)
    assert probe(masked_cfg, CrowdNavVectorEnv(num_envs=2, scenario="room", mask_wall_turns=True)) == "vector"
    circle = CrowdNavVectorEnv(num_envs=2, mask_wall_turns=True)
    _, info = circle.reset(seed=0)
    assert info["action_mask"].all()
    assert wall_turn_mask(circle.world, 26).all()


def test_a_run_on_the_masked_room_stores_masks(tmp_path):
    from dqnlab.config import load_config
    from dqnlab.training.parts import assemble

    cfg = load_config("cartpole", [f"env.id={ENV_ID}", "env.kwargs={scenario: room, mask_wall_turns: true}",
                                   "env.num_envs=2", "replay.capacity=1000", "train.total_steps=200"])
    parts = assemble(cfg, tmp_path, progress=False)
    try:
        assert parts.replay.mask_actions == 21 and parts.collector.masks.source == "vector"
        parts.collector.reset(seed=0)
        for _ in range(20):
            actions, _ = parts.collector.act(1.0)
            assert parts.collector.mask[np.arange(2), actions].all()
            step = parts.collector.step(actions)
            parts.collector.store(step, step.reward, step.terminated)
            parts.collector.advance(step)
        assert len(parts.replay) >= 18 and parts.replay.next_mask[: len(parts.replay)].any(axis=1).all()
    finally:
        parts.envs.close()
        parts.evaluator.close()

