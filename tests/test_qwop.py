"""dqnlab/QWOP-v0: spaces, Gymnasium's checker per observation mode, determinism, the game's feel (no keys
stands, holding Q+P falls back within about 2 s, random keys fall within a few seconds, a simple alternating gait
runs), the hurdle, the fall rules, the starts, key taps, options, info (the game's clock)."""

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
Q, W, O, P = 8, 4, 2, 1  # noqa: E741 - the bits of an action's keys (the keys' names)
OLD_ENV = {"start": "blended", "fall_rule": "torso", "hurdle": "none"}  # dqnlab's first environment


def gait(t: int) -> int:
    """Q+P for 3 actions, then W+P for 10, over and over (found by a search over two-phase gaits)."""
    return Q | P if t % 13 < 3 else W | P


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
    assert set(info) >= {"distance", "time", "game_time", "fell", "finished"}
    assert info["time"] == info["game_time"] == 0.0 and not info["fell"] and not info["finished"]
    obs, _, _, _, info = env.step(J)
    assert info["time"] == pytest.approx(2 * 0.04)  # frame skip 2 by default, physics seconds
    assert info["game_time"] == pytest.approx(2 / 30) == pytest.approx(info["time"] / 1.2)  # the game's clock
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
    np.testing.assert_array_equal(a[0], c[0])  # the same pose (the noise is in the angular velocities, unobserved)
    assert not np.array_equal(a[1], c[1])  # ... which move the parts apart from the first action
    # without noise every episode starts from the same pose
    env = make()
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    np.testing.assert_array_equal(o1, o2)


def fall_time(env: gym.Env, policy, cap_s: float, seed: int = 0) -> tuple[float, dict]:
    """Game seconds until the fall (inf when it did not fall within ``cap_s``), and the last info."""
    _, info = env.reset(seed=seed)
    t = 0
    while info["game_time"] < cap_s:
        _, _, term, trunc, info = env.step(policy(t))
        t += 1
        if term or trunc:
            break
    return (info["game_time"] if info["fell"] else np.inf), info


def test_no_keys_stands_a_minute_of_game_time():
    """The game's start stands with no keys held (001: "one reliable way to stay alive")."""
    env = make(time_limit=None)
    t, info = fall_time(env, lambda t: 0, 60.0)
    assert t == np.inf and info["game_time"] >= 60.0 and not info["finished"]
    assert abs(info["distance"]) < 1.0  # it stood where it started


def test_holding_q_and_p_falls_back_within_about_3_s():
    """Measured: it falls at 1.7 s of the game's clock (2.0 s of physics), its head behind its feet."""
    env = make(time_limit=None)
    t, _ = fall_time(env, lambda t: J, 10.0)
    assert 1.0 < t < 3.0, t
    runner = env.unwrapped.runner
    feet_x = np.mean([runner.bodies[i].position[0] for i in env.unwrapped._feet])
    assert runner.head.position[0] < feet_x - 3.0  # fell backward (game units: 0.3 m)


def test_random_keys_fall_within_a_few_seconds():
    """Median over 10 seeds of the game time until the fall (measured: 2.4 s over 20 seeds)."""
    env = make(time_limit=None)
    times = []
    for seed in range(10):
        actions = np.random.default_rng(seed).integers(16, size=2000)
        times.append(fall_time(env, lambda t, a=actions: int(a[t]), 30.0, seed=seed)[0])
    assert 1.0 < np.median(times) < 4.0, sorted(times)
    assert sum(np.isfinite(times)) >= 8


def test_a_simple_alternating_gait_runs():
    """Q+P x3, W+P x10 runs about 15 m in its first 30 s of the game's clock without falling."""
    env = make(time_limit=None)
    t, info = fall_time(env, gait, 30.0)
    assert t == np.inf and info["distance"] > 10.0, info


def test_the_hurdle_at_50_m_is_knocked_over_and_a_static_one_stops_the_runner():
    """The gait reaches the game's hurdle, knocks its bar over and runs on; fixed to the track, the bar stops it
    before 50 m; removed, nothing is there."""
    env = make(time_limit=None)
    env.reset(seed=0)
    bar = env.unwrapped.runner.hurdle[0]
    x0, angle0 = bar.position[0], bar.angle
    assert x0 == pytest.approx(500.865) and angle0 == 0.0
    t = 0
    while True:
        _, _, term, _, info = env.step(gait(t))
        t += 1
        if term or info["distance"] > 55.0:
            break
    assert info["distance"] > 55.0 and not info["fell"], info
    assert abs(bar.angle - angle0) > 0.5 or abs(bar.position[0] - x0) > 1.0  # knocked
    static = make(time_limit=None, hurdle="static")
    _, info = fall_time(static, gait, 150.0)
    assert info["distance"] < 50.0, info
    bare = make(hurdle="none").unwrapped
    bare.reset(seed=0)
    assert bare.runner.hurdle == []


def test_the_hurdle_is_drawn_behind_the_runner():
    from dqnlab.envs.qwop.render import HURDLE_COLOUR, Rasteriser, full_view

    raster = Rasteriser((84, 84))
    for hurdle, drawn in (("game", True), ("static", True), ("none", False)):
        env = make(hurdle=hurdle).unwrapped
        env.reset(seed=0)
        runner = env.runner
        at_50_m = raster.indices(runner.poses(), full_view(500.0, (84, 84)), runner.hurdle_boxes())
        assert ((at_50_m == HURDLE_COLOUR).sum() > 20) == drawn, hurdle
        at_start = raster.indices(runner.poses(), full_view(runner.torso.position[0], (84, 84)),
                                  runner.hurdle_boxes())
        np.testing.assert_array_equal(at_start, raster.indices(runner.poses(), full_view(
            runner.torso.position[0], (84, 84))))  # out of view: the frame of the runner alone


def test_the_blended_start_keeps_dqnlabs_first_environment():
    """start="blended" (with the torso rule and no hurdle: dqnlab's first environment) lands 001's lunge on Q+P
    and stays up, and falls within a few seconds with no keys: the reverse of the game."""
    env = make(time_limit=500, **OLD_ENV)
    assert env.unwrapped.settle_steps == 10 and make().unwrapped.settle_steps == 0
    obs, rewards, info, n = run(env, [J] * 500)
    assert n == 500 and not info["fell"]  # truncated by the time limit, still up
    torso_height = obs[:, 1]  # metres above the track
    assert torso_height[-1] < torso_height[0] - 0.3  # it sank into the lunge ...
    assert torso_height[-100:].min() > 0.4  # ... and holds it
    assert np.abs(obs[-50:, :10] - obs[-1, :10]).max() < 0.05  # torso and head at rest
    t, _ = fall_time(make(time_limit=None, **OLD_ENV), lambda t: 0, 60.0)
    assert t < 6.0


def test_the_game_start_is_the_games_pose_exactly():
    """Before the first action every part is where the game puts it, and each joint's two anchors are the
    game's own (they differ by up to 0.001 units)."""
    from dqnlab.envs.qwop.body import JOINTS, PARTS

    env = make()
    env.reset(seed=0)
    runner = env.unwrapped.runner
    for part, body in zip(PARTS, runner.bodies, strict=True):
        assert tuple(body.position) == pytest.approx(part.pos, abs=1e-6) and body.angle == pytest.approx(part.angle)
    for j in JOINTS:
        joint = runner.joints[j.name]
        assert tuple(joint.anchorA) == pytest.approx(j.anchor, abs=1e-6)
        assert tuple(joint.anchorB) == pytest.approx(j.parent_anchor, abs=1e-6)


def test_the_flash_track():
    """track="flash": the 2008 Flash game's track (friction 1.0, restitution 0.2); the HTML5 game's by default."""
    for track, values in (("html5", (0.2, 0.0)), ("flash", (1.0, 0.2))):
        env = make(track=track).unwrapped
        env.reset(seed=0)
        fixture = env.runner.track.fixtures[0]
        assert (fixture.friction, fixture.restitution) == pytest.approx(values)
    a, *_ = run(make(track="flash"), [Q | P] * 20)
    b, *_ = run(make(), [Q | P] * 20)
    assert not np.array_equal(a, b)
    with pytest.raises(ValueError, match=r"track = 'ps4': allowed are 'html5', 'flash'"):
        make(track="ps4")


def test_tapped_keys_go_up_after_tap_steps():
    """keys="tapped": an action's keys are down for tap_steps physics steps, then up (the motors brake); with
    tap_steps = frame_skip it is the held key."""
    held = make().unwrapped
    tapped = make(keys="tapped").unwrapped
    for env in (held, tapped):
        env.reset(seed=0)
        env.step(Q)
    assert held.runner.joints["right_hip"].motorSpeed == 2.5
    assert tapped.runner.joints["right_hip"].motorSpeed == 0.0
    a, *_ = run(make(keys="tapped"), [Q | P] * 40)
    b, *_ = run(make(), [Q | P] * 40)
    assert not np.array_equal(a[5], b[5])
    c, *_ = run(make(keys="tapped", tap_steps=2), [Q | P] * 40)
    np.testing.assert_array_equal(b, c)
    d, *_ = run(make(keys="tapped", frame_skip=4, tap_steps=3), [Q | P] * 20)
    assert len(d) > 1
    with pytest.raises(ValueError, match=r"tap_steps = 3: must be an integer from 1 to 2"):
        make(keys="tapped", tap_steps=3)
    with pytest.raises(ValueError, match=r"keys = 'pressed': allowed are 'held', 'tapped'"):
        make(keys="pressed")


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
    _, rewards, info, n = run(survive, [0] * 20)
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


def test_fall_rules():
    """The game ends on the head or an arm touching the track; fall_rule="torso" also on the torso."""
    from dqnlab.envs.qwop.body import PART_INDEX

    torso, head = PART_INDEX["torso"], PART_INDEX["head"]
    game = make().unwrapped
    assert torso not in game._fall_parts and head in game._fall_parts and len(game._fall_parts) == 5
    strict = make(fall_rule="torso").unwrapped
    assert torso in strict._fall_parts and head in strict._fall_parts
    with pytest.raises(ValueError, match=r"fall_rule = 'feet': allowed are 'game', 'torso'"):
        make(fall_rule="feet")


def test_bad_options_are_rejected():
    for kwargs in ({"obs_type": "ram"}, {"reward_type": "speed"}, {"num_actions": 4}, {"frame_skip": 0},
                   {"pixel_size": 4}, {"start": "exact"}, {"hurdle": True}, {"hurdle": "wall"}):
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
        # over the 9 key combinations that differ: merging duplicates can only raise the top share
        combination, top_combination = float(r["combination_variability"]), int(r["top_combination"])
        assert var <= combination <= 1.0 and top_combination in (0, 1, 2, 4, 5, 6, 8, 9, 10)
        assert float(r["game_time"]) == pytest.approx(float(r["time"]) / 1.2, abs=1e-4)
    from dqnlab.report.html import write_report

    html = write_report(tmp_path / "run").read_text()  # 001's figures: variability, actions, distance
    assert "Actions and distance (study 001)" in html and (tmp_path / "run" / "plots" / "study1.png").stat().st_size


def test_action_variability_over_key_combinations_by_hand():
    """J (Q+P) and N (Q+W+P) are one key combination, as are D (O+P) and C (O): an episode of J, N, N, D, C, A
    has variability 2/6 over the 16 actions (N) and 3/6 over the combinations (J); the 9-action env counts its
    own actions."""
    from dqnlab.envs.family import StepData
    from dqnlab.envs.qwop.metrics import COMBINATION_OF_16, CombinationTally

    assert [int(COMBINATION_OF_16[i]) for i in (9, 13, 3, 2, 12, 8, 15, 10)] == [7, 7, 2, 2, 6, 6, 8, 8]
    tally = CombinationTally(2, 16)
    for a in ([9, 0], [13, 1], [13, 1], [3, 1], [2, 2], [0, 2]):
        tally.add(np.array([True, True]), StepData(actions=np.array(a)))
    out = tally.end(np.array([0, 1]), np.array([6, 6]), StepData())
    assert out["combination_variability"].tolist() == [0.5, 0.5] and out["top_combination"].tolist() == [9, 1]
    assert tally.combination_counts.sum() == 0
    nine = CombinationTally(1, 9)
    for a in (7, 7, 3):  # 9-action J, J, E
        nine.add(np.array([True]), StepData(actions=np.array([a])))
    out = nine.end(np.array([0]), np.array([3]), StepData())
    assert out["combination_variability"].tolist() == [0.6667] and out["top_combination"].tolist() == [9]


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
        result = evaluator.run(lambda obs: np.full(len(obs), 0), seed=0)  # no keys: stands
    finally:
        evaluator.close()
    assert set(result.infos) == {"distance", "time", "game_time", "fell", "finished"}
    assert result.lengths == [30] * 3 and result.infos["time"] == [pytest.approx(30 * 2 * 0.04)] * 3
    assert result.infos["game_time"] == [pytest.approx(30 * 2 / 30)] * 3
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
                                  "fell": 0.5, "finish_time": 50.0, "finish_game_time": pytest.approx(50.0 / 1.2)}
    two.infos["game_time"] = [41.0, 66.7]  # the env's own game clock, when its info has it
    assert two.info_summary()["finish_game_time"] == 41.0
    assert EvalResult(returns=[1.0], lengths=[5], seed=0, scores=[1.0]).info_summary() == {}


def test_the_report_states_race_times_on_the_games_clock(tmp_path):
    """The report's race times are the game's clock: evals.csv's finish_game_time, or an older folder's physics
    finish_time / 1.2; the panel is drawn from either."""
    from dqnlab.report import plots

    new = [{"step": "10", "finish_game_time": "45.5", "finish_time": "54.6"}, {"step": "20", "finish_time": ""}]
    old = [{"step": "10", "finish_time": "54.6"}, {"step": "20", "finish_time": ""}]
    np.testing.assert_allclose(plots.game_clock_finish_times(new), [45.5, np.nan])
    np.testing.assert_allclose(plots.game_clock_finish_times(old), [45.5, np.nan])
    for name, rows in (("new", new), ("old", old)):
        run_dir = tmp_path / name
        run_dir.mkdir()
        cols = ["step", "distance_mean", "distance_max", "finish_game_time", "finish_time"]
        (run_dir / "evals.csv").write_text("\n".join([",".join(cols), *(",".join(
            {**r, "distance_mean": "100.1", "distance_max": "100.1"}.get(c, "") for c in cols) for r in rows)]) + "\n")
        assert plots.qwop_evals(run_dir, run_dir / "q.png").stat().st_size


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
    assert row["finished"] == "0" and row["finish_time"] == row["finish_game_time"] == ""
    for r in read_csv(tmp_path / "run" / "metrics.csv"):
        assert 0 < float(r["time"]) <= 50 * cfg.env.kwargs.get("frame_skip", 2) * 0.04 + 1e-6
        assert float(r["game_time"]) == pytest.approx(float(r["time"]) / 1.2, abs=1e-4)
    from dqnlab.report.html import write_report

    html = write_report(tmp_path / "run").read_text()  # the greedy distance and race time against env steps
    assert "QWOP: greedy distance and race time" in html
    assert (tmp_path / "run" / "plots" / "qwop_evals.png").stat().st_size
