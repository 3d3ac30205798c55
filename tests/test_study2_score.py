"""Study 002's MountainCar: the speed-shaped reward and the score, against values computed by hand."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dqnlab.config import ConfigError, EnvConfig, load_config
from dqnlab.envs import families_for
from dqnlab.envs.stats import FLAG_BONUS, EpisodeStats, study2_speed_reward
from dqnlab.training.evaluate import Evaluator
from dqnlab.training.log import read_csv
from dqnlab.training.run import run


def pump(obs: np.ndarray) -> np.ndarray:
    """Push the way the car moves: reaches the flag in about 120 steps."""
    return np.where(obs[:, 1] >= 0, 2, 0)


def scripted_episode(seed: int, policy) -> tuple[list[float], bool, float]:
    """By hand, one env: the speed term of every step, whether the flag was reached, the highest position."""
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=seed)
    speeds, top = [], -np.inf
    while True:
        obs, _, terminated, truncated, _ = env.step(int(policy(obs[None])[0]))
        speeds.append(abs(float(obs[1])))
        top = max(top, float(obs[0]))
        if terminated or truncated:
            return speeds, bool(terminated), top


@pytest.mark.parametrize("policy, flag", [(pump, True), (lambda obs: np.ones(len(obs), dtype=int), False)])
def test_reward_and_score_by_hand(policy, flag):
    speeds, reached, top = scripted_episode(3, policy)
    assert reached is flag  # pumping reaches the flag; doing nothing does not, and the episode runs 200 steps
    # 002's score: the summed speed of the steps, the flag's step worth 10 in place of its speed
    expected_score = float(np.sum(speeds[:-1])) + (FLAG_BONUS if flag else speeds[-1])
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=3)
    stats = EpisodeStats(1, families_for(EnvConfig(id="MountainCar-v0")))
    shaped = []
    while True:
        obs, reward, terminated, truncated, _ = env.step(int(policy(obs[None])[0]))
        r = study2_speed_reward(obs[None], np.array([terminated]))
        shaped.append(float(r[0]))
        ended = stats.update(np.array([reward]), np.array([terminated or truncated]), np.array([True]),
                             train_reward=r, next_obs=obs[None], terminated=np.array([terminated]))
        if terminated or truncated:
            break
    # |v| on every step, and 10 in its place on the step that reaches the flag
    assert shaped[:-1] == pytest.approx(speeds[:-1], rel=1e-6)
    assert shaped[-1] == pytest.approx(FLAG_BONUS if flag else speeds[-1], rel=1e-6)
    row = ended.rows()[0]
    assert row["return"] == -len(speeds)  # the environment's own reward: -1 a step
    assert row["train_return"] == pytest.approx(sum(shaped), rel=1e-6)
    assert row["score"] == pytest.approx(expected_score, rel=1e-6)
    assert row["score"] == pytest.approx(row["train_return"], rel=1e-6), "the score is the shaped return"
    assert row["max_position"] == pytest.approx(top)
    if flag:
        assert 10 + 2 < row["score"] < 10 + 6  # pumping: ~2-3 of summed speed in ~120 steps, plus the flag
    else:
        assert len(speeds) == 200 and 0 < row["score"] < 200 * 0.07  # no flag: the speed alone, under 14


def test_evaluator_reports_score_beside_return():
    evaluator = Evaluator(EnvConfig(id="MountainCar-v0"), episodes=4)
    try:
        result = evaluator.run(pump, seed=100)
    finally:
        evaluator.close()
    for i in range(4):  # copy i starts from seed 100 + i
        speeds, reached, _ = scripted_episode(100 + i, pump)
        assert result.returns[i] == -len(speeds) and reached
        assert result.scores[i] == pytest.approx(np.sum(speeds[:-1]) + FLAG_BONUS, rel=1e-6)
    d = result.as_dict()
    assert d["mean_score"] == pytest.approx(np.mean(result.scores)) and d["mean_return"] < 0


def test_score_is_the_return_elsewhere():
    evaluator = Evaluator(EnvConfig(id="CartPole-v1"), episodes=3)
    try:
        result = evaluator.run(lambda obs: np.zeros(len(obs), dtype=int), seed=5)
    finally:
        evaluator.close()
    assert result.scores == result.returns


def test_shaped_run_keeps_reward_and_score_apart(tmp_path):
    cfg = load_config("cartpole", ["env.id=MountainCar-v0", "env.num_envs=2", "env.reward=study2-speed",
                                   "train.total_steps=1000", "train.learning_starts=200", "train.eval_every=0",
                                   "train.eval_episodes=2", "train.stop_threshold=null", "train.stop_after_evals=null"])
    s = run(cfg, tmp_path / "run", progress=False).summary
    rows = read_csv(tmp_path / "run" / "metrics.csv")
    assert len(rows) >= 4
    for r in rows:
        length, ret, train, score = int(r["length"]), float(r["return"]), float(r["train_return"]), float(r["score"])
        flag = ret > -200
        assert train > 0 > ret  # it learned from speed; the logged return is the game's -1 a step
        # both the score and train_return: the summed speed, 10 in place of the flag step's
        assert score == pytest.approx(train, rel=1e-4) and (score >= FLAG_BONUS) == flag and length <= 200
        assert -1.2 <= float(r["max_position"]) <= 0.6
    evals = read_csv(tmp_path / "run" / "evals.csv")
    assert float(evals[-1]["score_mean"]) == pytest.approx(s["final_eval_score"], rel=1e-5)
    assert float(evals[-1]["mean"]) == pytest.approx(s["final_eval_mean"]) and s["final_eval_mean"] < 0
    # judged by score, the best evaluation still keeps its return and its score under their own names
    cfg2 = load_config("cartpole", ["env.id=MountainCar-v0", "train.total_steps=600", "train.learning_starts=100",
                                    "train.eval_every=200", "train.eval_episodes=2", "train.stop_metric=score",
                                    "train.stop_threshold=null", "train.stop_after_evals=null"])
    s2 = run(cfg2, tmp_path / "by-score", progress=False).summary
    evals2 = read_csv(tmp_path / "by-score" / "evals.csv")
    best = max(evals2, key=lambda r: float(r["score_mean"]))
    assert s2["best_eval_step"] == int(best["step"]) and s2["stop_metric"] == "score"
    assert s2["best_eval_score"] == pytest.approx(float(best["score_mean"]), rel=1e-5) and s2["best_eval_score"] > 0
    assert s2["best_eval_mean"] == pytest.approx(float(best["mean"])) and s2["best_eval_mean"] < 0


def test_study2_speed_is_only_for_mountaincar():
    with pytest.raises(ConfigError, match=r"env.reward = 'study2-speed'.*'CartPole-v1'"):
        load_config("cartpole", ["env.reward=study2-speed"])
    with pytest.raises(ConfigError, match=r"env.reward = 'speed': Input should be 'env' or 'study2-speed'"):
        load_config("cartpole", ["env.reward=speed"])


@pytest.mark.parametrize("metric", ["score", "return"])
def test_stop_metric(tmp_path, metric):
    """On MountainCar the score is >= 0 (speed) and the return < 0 (-1 a step): a threshold of 0 held for two
    episodes stops a score-judged run after two episodes, and never a return-judged one."""
    cfg = load_config("cartpole", ["env.id=MountainCar-v0", "env.num_envs=1", f"train.stop_metric={metric}",
                                   "train.stop_threshold=0", "train.stop_after_episodes=2", "train.total_steps=800",
                                   "train.eval_every=0", "train.stop_after_evals=null"])
    s = run(cfg, tmp_path / "run", progress=False).summary
    assert s["stop_metric"] == metric
    if metric == "score":
        assert s["episodes"] == 2 and s["stop_reason"] == "score >= 0.0 for 2 episodes in a row"
    else:
        assert s["episodes"] == 4 and s["stop_reason"] == "reached train.total_steps = 800"
