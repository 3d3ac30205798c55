"""train.update = 'episode_end' (study 000's regime): after a vector step in which an episode ended, update_epochs
passes over the whole replay in shuffled minibatches; never between episode ends; resumed bit for bit; refused
with prioritized replay and by populations. Also the study-0 presets that use it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError, load_config
from dqnlab.population.members import check_members, unstacked
from dqnlab.replay import UniformReplay
from dqnlab.report import plots
from dqnlab.training.learn import Diverged, Learner
from dqnlab.training.log import read_csv
from dqnlab.training.run import run
from dqnlab.training.state import Counters
from resume_check import assert_same_records, assert_same_tensors, whole_and_resumed


class Recorder:
    """An agent that keeps the batches it is given and reports a loss of its choosing."""

    def __init__(self, loss: float = 0.5):
        self.batches, self.updates, self.loss = [], 0, loss

    def learn(self, batch):
        self.batches.append(batch)
        self.updates += 1
        return type("Info", (), {"loss": self.loss})()


def _replay(n: int) -> UniformReplay:
    """n transitions; slot i holds obs [i], action i % 2 and reward (value) 10 + i."""
    r = UniformReplay(50, (1,), np.float32, 0.9, variable_discount=True)
    i = np.arange(n)
    r.add(i[:, None].astype(np.float32), i % 2, (10 + i).astype(np.float32), i[:, None].astype(np.float32),
          np.ones(n, bool), np.zeros(n, bool), discount=np.full(n, 0.9, np.float32))
    return r


def _learner(overrides, replay, agent, seed=0):
    cfg = load_config("study0-heads", overrides)
    c = Counters()
    return Learner(cfg, agent, replay, np.random.default_rng(seed), c), c


def test_a_fit_is_epochs_of_shuffled_minibatches_over_the_whole_replay():
    agent, replay = Recorder(), _replay(7)
    learner, c = _learner(["train.update_epochs=2", "replay.batch_size=3"], replay, agent)
    c.env_steps = 7
    assert learner.learn_due() is None and agent.updates == 0  # no episode has ended yet
    c.episodes = 1
    assert learner.learn_due() == 0.5
    assert [len(b.action) for b in agent.batches] == [3, 3, 1, 3, 3, 1]  # Keras' fit: the last batch is the rest
    rng = np.random.default_rng(0)  # the learner's generator, drawn from in the same order
    for epoch in range(2):
        order = np.concatenate([b.indices for b in agent.batches[3 * epoch:3 * epoch + 3]])
        np.testing.assert_array_equal(order, rng.permutation(7))
        for b in agent.batches[3 * epoch:3 * epoch + 3]:  # each slot's own (s, a, v)
            np.testing.assert_array_equal(b.obs[:, 0], b.indices)
            np.testing.assert_array_equal(b.action, b.indices % 2)
            np.testing.assert_array_equal(b.reward, 10 + b.indices)
    assert c.last_loss == 0.5 and c.fitted_episodes == 1
    assert learner.learn_due() is None and agent.updates == 6  # nothing more until the next episode ends
    c.episodes = 3  # two episodes ended in one vector step: one fit
    learner.learn_due()
    assert agent.updates == 12


def test_no_fit_before_learning_starts_and_those_episodes_are_not_fitted_later():
    agent, replay = Recorder(), _replay(5)
    learner, c = _learner(["train.learning_starts=10"], replay, agent)
    c.env_steps, c.episodes = 5, 1
    assert learner.learn_due() is None and agent.updates == 0
    c.env_steps = 12
    assert learner.learn_due() is None and agent.updates == 0
    c.episodes = 2
    learner.learn_due()
    assert agent.updates == 10  # 10 epochs of one minibatch (5 transitions, batch 32)


def test_a_non_finite_loss_stops_the_fit():
    agent = Recorder(loss=math.nan)
    learner, c = _learner([], _replay(4), agent)
    c.env_steps, c.episodes = 4, 1
    with pytest.raises(Diverged):
        learner.learn_due()


def test_config_checks():
    with pytest.raises(ConfigError, match=r"train.update = 'episode_end' .* replay.kind = 'prioritized'"):
        load_config("study0-heads", ["replay.kind=prioritized"])
    with pytest.raises(ConfigError, match="train.update = 'after_episode'"):
        load_config("study0-heads", ["train.update=after_episode"])
    with pytest.raises(ConfigError, match="train.update_epochs = 0"):
        load_config("study0-heads", ["train.update_epochs=0"])
    assert load_config("cartpole").train.update == "steps"  # the default: gradient steps on the clock


def test_populations_refuse_it_in_words(tmp_path):
    cfg = load_config("study0-heads")
    assert unstacked(cfg) == "train.update = 'episode_end'"
    with pytest.raises(ConfigError, match="train.update = 'episode_end'"):
        check_members([cfg, load_config("study0-heads", seed=1)])
    assert unstacked(load_config("study0-heads-tuned")) is None
    result = CliRunner().invoke(app, ["train", "study0-heads", "--seeds", "0-1", "--out", str(tmp_path / "pop")])
    assert result.exit_code != 0 and "train.update = 'episode_end'" in result.output
    assert not (tmp_path / "pop" / "population.json").exists()


@pytest.mark.parametrize("preset", ["study0-heads", "study0-in-input", "study0-in-output"])
def test_study0_presets_are_000s_regime(preset):
    cfg = load_config(preset)
    assert cfg.env.id == "CartPole-v0" and cfg.env.num_envs == 1 and cfg.env.terminal_reward == 0.0
    assert cfg.train.update == "episode_end" and cfg.train.update_epochs == 10 and cfg.train.learning_starts == 0
    assert cfg.replay.capacity == 200 and cfg.replay.batch_size == 32  # the queue of 200, Keras' batch of 32
    assert cfg.agent.target == "mc" and cfg.agent.gamma == 0.9 and cfg.agent.max_grad_norm is None


def test_the_variant_keeps_the_tuned_regime():
    tuned, cartpole = load_config("study0-heads-tuned"), load_config("cartpole")
    assert tuned.net.name == "study0-heads" and tuned.agent.target == "mc" and tuned.train.update == "steps"
    assert tuned.env.num_envs == cartpole.env.num_envs and tuned.train.gradient_steps == cartpole.train.gradient_steps


def test_a_study0_run_fits_after_every_episode_over_the_last_200_triplets(tmp_path):
    """Gradient steps, by hand from metrics.csv: after episode k, 3 epochs of ceil(min(200, steps so far) / 32)."""
    cfg = load_config("study0-heads", ["train.total_steps=1000", "train.eval_every=0", "train.update_epochs=3"])
    d = run(cfg, tmp_path / "r", progress=False).run_dir
    summary = json.loads((d / "summary.json").read_text())
    rows = read_csv(d / "metrics.csv")
    stored = np.cumsum([int(r["length"]) for r in rows])  # Monte-Carlo triplets enter at the episode's end
    expected = sum(3 * math.ceil(min(200, int(s)) / 32) for s in stored)
    assert summary["gradient_steps"] == expected and len(rows) >= 5
    values = read_csv(d / "values.csv")
    assert len(values) == stored[-1]  # one predicted value beside its return per step of every episode
    written = [p.name for p in plots.study0(d, tmp_path / "plots")]  # 000's plot of value against return
    assert "study0_values.png" in written and (tmp_path / "plots" / "study0_values.png").stat().st_size > 0


def test_paused_and_resumed_fit_is_bit_for_bit_the_uninterrupted_one(tmp_path):
    cfg = load_config("study0-heads", ["train.total_steps=800", "train.eval_every=300", "train.eval_episodes=2",
                                       "train.update_epochs=3", "train.checkpoint_every_episodes=5"])
    whole, parts = whole_and_resumed(cfg, tmp_path, pause_at=400)
    assert_same_tensors(whole, parts)
    assert_same_records(whole, parts)
