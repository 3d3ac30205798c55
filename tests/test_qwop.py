"""dqnlab/QWOP-v0: spaces, Gymnasium's checker per observation mode, determinism, the feel
(random keys fall within a few seconds; holding Q+P lands 001's lunge and stays up), options, info."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # the checker also opens the human mode: no display here

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dqnlab.envs  # noqa: F401 - registers dqnlab/QWOP-v0

pytest.importorskip("Box2D")

ENV_ID = "dqnlab/QWOP-v0"
J = 9  # 001's letter J: Q+P


def make(**kwargs) -> gym.Env:
    return gym.make(ENV_ID, **kwargs)


def run(env: gym.Env, actions, seed: int = 0) -> tuple[np.ndarray, list[float], dict, int]:
    """Observations, rewards, the last info and the number of actions until the episode ended."""
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    n = 0
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        n += 1
        if term or trunc:
            break
    return np.array(observations), rewards, info, n


def test_registered_without_importing_box2d_until_made():
    spec = gym.spec(ENV_ID)
    assert spec.entry_point == "dqnlab.envs.qwop.env:QWOPEnv"


def test_spaces_and_info():
    env = make()
    assert env.action_space == gym.spaces.Discrete(16)
    assert env.observation_space.shape == (64,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"distance", "time", "fell", "finished"}
    assert info["time"] == 0.0 and not info["fell"] and not info["finished"]
    obs, _, _, _, info = env.step(J)
    assert info["time"] == pytest.approx(2 * 0.04)  # frame skip 2 by default, physics seconds
    np.testing.assert_array_equal(obs[-4:], [1, 0, 0, 1])  # the keys of the action just taken: Q, P


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"obs_type": "pixels"},
        {"obs_type": "pixels", "pixel_color": "rgb"},
        {"obs_type": "pixels", "pixel_view": "crop"},
        {"obs_type": "pixels", "pixel_color": "rgb", "pixel_view": "crop", "pixel_size": (48, 64)},
    ],
)
def test_check_env_passes(kwargs):
    env = make(**kwargs)
    check_env(env.unwrapped)


@pytest.mark.parametrize(
    ("kwargs", "shape"),
    [
        ({}, (84, 84)),
        ({"pixel_color": "rgb"}, (3, 84, 84)),
        ({"pixel_view": "crop", "pixel_size": 64}, (64, 64)),
        ({"pixel_size": (60, 100)}, (60, 100)),
    ],
)
def test_pixels_shape_and_dtype(kwargs, shape):
    env = make(obs_type="pixels", **kwargs)
    obs, _ = env.reset(seed=0)
    assert obs.shape == shape and obs.dtype == np.uint8
    assert env.observation_space.shape == shape
    assert len(np.unique(obs)) > 2  # the runner, the track and the sky are drawn
    obs2, *_ = env.step(J)
    assert not np.array_equal(obs, obs2)


def test_render_rgb_array():
    env = make(render_mode="rgb_array", render_size=(100, 160))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (100, 160, 3) and frame.dtype == np.uint8


def test_same_seed_same_trajectory():
    env = make(reset_noise=0.5)
    actions = np.random.default_rng(3).integers(16, size=200)
    a, ra, ia, na = run(env, actions, seed=7)
    b, rb, ib, nb = run(env, actions, seed=7)
    np.testing.assert_array_equal(a, b)
    assert ra == rb and ia == ib and na == nb
    c, *_ = run(env, actions, seed=8)  # the noise is seeded: another seed starts elsewhere
    assert not np.array_equal(a[0], c[0])
    # without noise every episode starts from the same pose
    env = make()
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    np.testing.assert_array_equal(o1, o2)


def test_random_keys_fall_within_a_few_seconds():
    """Median over 20 seeds of the race time until the fall (measured: 55.5 actions = 4.4 s)."""
    env = make()
    times = []
    for seed in range(20):
        actions = np.random.default_rng(seed).integers(16, size=200)
        _, _, info, _ = run(env, actions, seed=seed)
        times.append(info["time"] if info["fell"] else np.inf)
    assert np.median(times) < 6.0, sorted(times)
    assert sum(np.isfinite(times)) >= 10


def test_holding_q_and_p_lands_a_lunge_that_stays_up():
    env = make(time_limit=500)
    obs, rewards, info, n = run(env, [J] * 500)
    assert n == 500 and not info["fell"]  # truncated by the time limit, still up
    torso_height = obs[:, 1]  # metres above the track
    assert torso_height[-1] < torso_height[0] - 0.3  # it sank into the lunge ...
    assert torso_height[-100:].min() > 0.4  # ... and holds it
    assert np.abs(obs[-50:, :10] - obs[-1, :10]).max() < 0.05  # torso and head at rest


def test_time_limit_truncates():
    env = make(time_limit=5)
    _, _, info, n = run(env, [0] * 10)
    assert n == 5 and not info["fell"]
    env = make(time_limit=5)
    env.reset(seed=0)
    for _ in range(4):
        assert env.step(0)[3] is False
    assert env.step(0)[3] is True


def test_nine_distinct_actions():
    env = make(num_actions=9)
    assert env.action_space == gym.spaces.Discrete(9)
    env16 = make()
    # 9-action index 7 is J (Q+P): same trajectory as 16-action 9
    a, *_ = run(env, [7] * 30)
    b, *_ = run(env16, [J] * 30)
    np.testing.assert_array_equal(a, b)
    # Q wins over W and O over P: M (Q+W) moves like I (Q); D (O+P) like C (O)
    for x, y in ((12, 8), (3, 2)):
        c, *_ = run(env16, [x] * 20)
        d, *_ = run(env16, [y] * 20)
        np.testing.assert_array_equal(c[:, :60], d[:, :60])


def test_reward_types():
    survive = make(reward_type="survive")
    _, rewards, info, n = run(survive, [J] * 20)
    assert rewards == [1.0] * 20
    _, rewards, info, n = run(survive, np.random.default_rng(1).integers(16, size=300))
    assert info["fell"] and rewards[-1] == 0.0 and all(r == 1.0 for r in rewards[:-1])
    distance = make()
    _, rewards, info, n = run(distance, np.random.default_rng(1).integers(16, size=300))
    assert info["fell"] and rewards[-1] < -10  # the fall penalty
    stand = make(step_cost=0.01, time_limit=3)
    _, rewards, info, _ = run(stand, [0] * 3)
    # the torso's forward speed over each action minus the step cost
    assert all(abs(r + 0.01) < 1.0 for r in rewards)


def test_torso_may_touch_option():
    from dqnlab.envs.qwop.body import PART_INDEX

    torso = PART_INDEX["torso"]
    assert torso in make().unwrapped._fall_parts
    lenient = make(torso_may_touch=True).unwrapped
    assert torso not in lenient._fall_parts and PART_INDEX["head"] in lenient._fall_parts


def test_bad_options_are_rejected():
    for kwargs in ({"obs_type": "ram"}, {"reward_type": "speed"}, {"num_actions": 4}, {"frame_skip": 0},
                   {"pixel_size": 4}):
        with pytest.raises(ValueError):
            make(**kwargs)


def test_training_records_001s_per_episode_columns(tmp_path):
    """A QWOP run's metrics.csv: actions executed (length), variability, the most common action, and the env's
    distance / fell / finished at each episode's end; variability is checked against the counts by hand."""
    from dqnlab.config import load_config
    from dqnlab.training.log import read_csv
    from dqnlab.training.run import run

    cfg = load_config("cartpole", ["env.id=dqnlab/QWOP-v0", "env.num_envs=2", "train.total_steps=600",
                                   "train.eval_every=0", "train.stop_threshold=null", "train.stop_after_evals=null",
                                   "train.learning_starts=100", "train.record_values=true"])
    run(cfg, tmp_path / "run", progress=False)
    rows = read_csv(tmp_path / "run" / "metrics.csv")
    assert rows
    for r in rows:
        length, var, top = int(r["length"]), float(r["variability"]), int(r["top_action"])
        assert 0 <= top < 16 and 1 / 16 <= var <= 1.0 and round(var * length) >= 1
        assert r["fell"] in ("True", "False") and r["finished"] == "False" and -5 < float(r["distance"]) < 100
    from dqnlab.report.html import write_report

    html = write_report(tmp_path / "run").read_text()  # 001's figures: variability, actions, distance
    assert "Actions and distance (study 001)" in html and (tmp_path / "run" / "plots" / "study1.png").stat().st_size


def test_study1_preset_trains_from_cropped_pixels(tmp_path):
    """Study 001's preset end to end for a few hundred actions: crop pixels through the small CNN, a checkpoint
    every 10 episodes, the survive reward (the return is the number of actions survived)."""
    from dqnlab.config import load_config
    from dqnlab.training.log import read_csv
    from dqnlab.training.run import run

    cfg = load_config("study1-qwop", ["train.total_steps=400", "train.learning_starts=100"])
    assert (cfg.env.kwargs["pixel_view"], cfg.net.family, cfg.agent.gamma, cfg.explore.decay) == \
        ("crop", "cnn", 0.95, 0.995)
    s = run(cfg, tmp_path / "run", progress=False).summary
    assert s["status"] == "finished" and s["gradient_steps"] > 0
    for r in read_csv(tmp_path / "run" / "metrics.csv"):
        assert float(r["return"]) in (int(r["length"]), int(r["length"]) - 1)  # 1 per action survived


def test_evaluations_report_distance_race_time_fell_finished():
    """Greedy evaluations keep the env's end-of-episode info: distance, race time, fell, finished per episode,
    and their summary (what evals.csv records)."""
    from dqnlab.config import EnvConfig
    from dqnlab.training.evaluate import EvalResult, Evaluator

    evaluator = Evaluator(EnvConfig(id=ENV_ID, kwargs={"time_limit": 30}), episodes=3)
    try:
        result = evaluator.run(lambda obs: np.full(len(obs), J), seed=0)  # 001's lunge: stays up
    finally:
        evaluator.close()
    assert set(result.infos) == {"distance", "time", "fell", "finished"}
    assert result.lengths == [30] * 3 and result.infos["time"] == [pytest.approx(30 * 2 * 0.04)] * 3
    assert result.infos["fell"] == [False] * 3 and result.infos["finished"] == [False] * 3
    s = result.info_summary()
    assert s["distance_mean"] == pytest.approx(np.mean(result.infos["distance"])) and s["finish_time"] is None
    assert s["fell"] == 0.0 and s["finished"] == 0.0 and 0 < s["distance_max"] < 10
    d = result.as_dict()
    assert d["distance_max"] == s["distance_max"] and d["infos"]["time"] == result.infos["time"]
    two = EvalResult(returns=[1.0, 2.0], lengths=[5, 6], seed=0, scores=[1.0, 2.0],
                     infos={"distance": [100.2, 40.0], "time": [50.0, 80.0], "fell": [False, True],
                            "finished": [True, False]})
    assert two.info_summary() == {"distance_mean": pytest.approx(70.1), "distance_max": 100.2, "finished": 0.5,
                                  "fell": 0.5, "finish_time": 50.0}
    assert EvalResult(returns=[1.0], lengths=[5], seed=0, scores=[1.0]).info_summary() == {}


def test_qwop_preset_trains_and_evaluates_distance(tmp_path):
    """The tuned preset end to end for a few hundred actions: state observations, the distance reward, Double
    DQN with a dueling head and n-step returns; its evaluation writes the greedy distance to evals.csv."""
    from dqnlab.config import load_config
    from dqnlab.training.log import read_csv
    from dqnlab.training.run import run

    cfg = load_config("qwop", ["train.total_steps=400", "train.learning_starts=100", "train.eval_every=400",
                               "train.eval_episodes=1", "replay.capacity=2000", "env.kwargs.time_limit=50"])
    assert (cfg.env.kwargs["obs_type"], cfg.env.kwargs["reward_type"]) == ("state", "distance")
    assert cfg.agent.double and cfg.net.head == "dueling" and cfg.agent.target == "nstep"
    s = run(cfg, tmp_path / "run", progress=False).summary
    assert s["status"] == "finished" and s["gradient_steps"] > 0
    (row,) = read_csv(tmp_path / "run" / "evals.csv")
    assert -5 < float(row["distance_mean"]) <= float(row["distance_max"]) < 100
    assert row["finished"] == "0" and row["finish_time"] == ""
    for r in read_csv(tmp_path / "run" / "metrics.csv"):
        assert 0 < float(r["time"]) <= 50 * cfg.env.kwargs.get("frame_skip", 2) * 0.04 + 1e-6
    from dqnlab.report.html import write_report

    html = write_report(tmp_path / "run").read_text()  # the greedy distance and race time against env steps
    assert "QWOP: greedy distance and race time" in html
    assert (tmp_path / "run" / "plots" / "qwop_evals.png").stat().st_size
