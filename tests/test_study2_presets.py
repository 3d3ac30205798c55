"""Study 002's presets, its text's (study2-*) and its code's (study2code-*): they load, run, and the code's
protocol does in a run what its options say, step by step."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import load_config
from dqnlab.training.log import read_csv
from dqnlab.training.loop import loop
from dqnlab.training.parts import assemble
from dqnlab.training.run import run
from resume_check import assert_same_records, assert_same_tensors, whole_and_resumed

TEXT = ["study2-cartpole", "study2-mountaincar", "study2-acrobot", "study2-acrobot-strict"]
CODE = ["study2code-cartpole", "study2code-mountaincar", "study2code-acrobot"]
SHORT = ["train.total_steps=400", "train.learning_starts=100", "train.eval_episodes=2"]


@pytest.mark.parametrize("preset", TEXT + CODE)
def test_each_preset_loads_and_runs_a_few_hundred_steps(preset, tmp_path):
    s = run(load_config(preset, SHORT), tmp_path / "r", progress=False).summary
    assert s["status"] == "finished" and s["env_steps"] == 400 and s["gradient_steps"] == 301
    assert s["final_eval_score"] is not None


def test_the_text_and_the_code_part_where_002_does():
    text, code = load_config("study2-cartpole"), load_config("study2code-cartpole")
    assert (text.agent.gamma, code.agent.gamma) == (0.93, 0.99)
    assert (text.explore.schedule, text.explore.decay) == ("per_update", 0.9997)
    assert code.explore.schedule == "per_step" and code.explore.decay == pytest.approx(1 / 1.0003, rel=1e-15)
    assert (text.agent.target_update, code.agent.target_update) == ("hard", "episode")
    assert (text.env.terminal_reward, text.env.time_limit_terminal) == (None, False)
    assert (code.env.terminal_reward, code.env.time_limit_terminal) == (-100, True)
    assert text.net.layer_activations == code.net.layer_activations == ["linear", "relu"]
    strict = load_config("study2-acrobot-strict")
    assert (strict.train.stop_threshold, strict.train.stop_after_episodes, strict.train.max_episodes) == \
        (-100, 20, 1000)


def _parts(preset, overrides, run_dir):
    run_dir.mkdir()
    parts = assemble(load_config(preset, overrides), run_dir, progress=False)
    loop(parts)
    return parts


@pytest.mark.parametrize("preset", ["study2code-cartpole", "study2-cartpole"])
def test_the_penalty_and_the_time_limit_as_stored(preset, tmp_path):
    """CartPole with a 30-step limit (so that random play meets it): under the code's protocol both the fall and
    the limit are stored as terminal with -100; under the text's (with 002's -100 asked for) the limit bootstraps
    and keeps its 1."""
    extra = [] if preset.startswith("study2code") else ["env.terminal_reward=-100"]
    parts = _parts(preset, ["env.kwargs={max_episode_steps: 30}", "env.vectorization=sync", "train.total_steps=600",
                            "train.learning_starts=100", "train.eval_episodes=1", *extra], tmp_path / "r")
    r = parts.replay
    n = len(r)
    reward, terminated, truncated = r.reward[:n], r.terminated[:n], r.truncated[:n]
    episodes = read_csv(tmp_path / "r" / "metrics.csv")
    limits = sum(int(row["length"]) == 30 for row in episodes)
    assert n == 600 and truncated.sum() >= 3 and truncated.sum() == limits
    if preset.startswith("study2code"):
        assert terminated.sum() == len(episodes), "every episode's last step is learned as terminal"
        assert set(reward[terminated]) == {-100.0} and set(reward[~terminated]) == {1.0}
        assert terminated[truncated].all()
    else:  # a fall on the limit's own step is both, and a fall
        only_limit = truncated & ~terminated
        assert only_limit.sum() >= 3 and set(reward[only_limit]) == {1.0}
        assert terminated.sum() + only_limit.sum() == len(episodes) and set(reward[terminated]) == {-100.0}
    assert all(float(row["return"]) == int(row["length"]) for row in episodes), "the logged return is the game's"


def test_epsilon_per_env_step_and_the_target_copied_after_each_episodes_learning(monkeypatch, tmp_path):
    calls = []
    original = DQNAgent.episodes_ended

    def spy(self, count):
        original(self, count)
        if count:
            same = all(torch.equal(a, b) for a, b in zip(self.online.parameters(), self.target.parameters(),
                                                         strict=True))
            calls.append((self.updates, same))

    monkeypatch.setattr(DQNAgent, "episodes_ended", spy)
    s = run(load_config("study2code-cartpole", ["train.total_steps=700", "train.learning_starts=200",
                                                "train.eval_episodes=1"]), tmp_path / "r", progress=False).summary
    rows = read_csv(tmp_path / "r" / "metrics.csv")
    steps = [int(row["step"]) for row in rows]
    assert len(rows) == s["episodes"] >= 10
    # a copy at every episode's end, after that step's gradient step (one per env step from step 200 on)
    assert calls == [(max(0, step - 200 + 1), True) for step in steps]
    # epsilon 1.0003 ** -(env steps before the step) on the episode's last step, learning or not
    for row, step in zip(rows, steps, strict=True):
        assert float(row["epsilon"]) == pytest.approx(round(1.0003 ** -(step - 1), 5), abs=1e-9)


def test_the_stop_on_the_mean_of_the_last_10_episodes_in_a_run(tmp_path):
    """Random CartPole play lasts about 22 steps: a threshold of 20 on the mean of the last 10 returns stops at
    the first window above it."""
    s = run(load_config("study2code-cartpole", ["train.stop_threshold=20", "train.total_steps=5000",
                                                "train.learning_starts=5000", "train.eval_episodes=1"]),
            tmp_path / "r", progress=False).summary
    returns = [float(row["return"]) for row in read_csv(tmp_path / "r" / "metrics.csv")]
    means = [np.mean(returns[k - 10:k]) for k in range(10, len(returns) + 1)]
    assert means[-1] > 20 and all(m <= 20 for m in means[:-1])
    assert s["stop_reason"] == f"mean return of the last 10 episodes {means[-1]:g} > 20.0"


@pytest.mark.parametrize("preset", ["study2code-cartpole", "study2code-acrobot"])
def test_the_codes_protocol_resumes_bit_for_bit(preset, tmp_path):
    """Paused mid-run and resumed: the episode-end target copies, the per-step epsilon and the stop window come
    back with the checkpoint, so the files and the last weights are the uninterrupted run's (on the environments
    whose state a checkpoint holds whole: CartPole and Acrobot, not MountainCar)."""
    cfg = load_config(preset, ["train.total_steps=1500", "train.learning_starts=300", "train.eval_every=500",
                               "train.eval_episodes=1", "train.checkpoint_every_episodes=3"])
    whole, parts = whole_and_resumed(cfg, tmp_path, pause_at=800)
    assert_same_tensors(whole, parts)
    assert_same_records(whole, parts)
