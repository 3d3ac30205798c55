"""DQfD's large-margin loss (``agent.demo_margin``, Hester et al. 2018) on the replay's demonstrations: the term by
hand, its place in the learner's loss, the replay's demonstration flags, and the configs that are refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.agent.targets import large_margin
from dqnlab.config import AgentConfig, ConfigError, NetConfig, load_config
from dqnlab.replay import Batch, PrioritizedReplay, UniformReplay


def test_the_margin_term_by_hand_and_its_gradient():
    q = torch.tensor([[1.0, 2.0, 0.5], [1.0, 2.0, 0.5], [3.0, 2.0, 0.5]], requires_grad=True)
    a = torch.tensor([0, 1, 0])
    m = large_margin(q, a, 0.8)
    # row 0: max(1 + 0, 2 + 0.8, 0.5 + 0.8) - 1 = 1.8; row 1: max(1.8, 2, 1.3) - 2 = 0; row 2: max(3, 2.8, 1.3) - 3 = 0
    torch.testing.assert_close(m, torch.tensor([1.8, 0.0, 0.0]))
    m.sum().backward()
    # row 0: +1 on the action that beats a_E, -1 on a_E; rows 1, 2: a_E is the max itself, so the two cancel
    torch.testing.assert_close(q.grad, torch.tensor([[-1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))


def _batch(rng, n=16, obs=4, demo=None) -> Batch:
    return Batch(obs=rng.normal(size=(n, obs)).astype(np.float32), action=rng.integers(0, 3, n),
                 reward=rng.normal(size=n).astype(np.float32), discount=np.full(n, 0.99, np.float32),
                 terminated=np.zeros(n, bool), next_obs=rng.normal(size=(n, obs)).astype(np.float32),
                 weights=np.ones(n, np.float32), indices=np.arange(n), demo=demo)


def test_the_learner_adds_lambda_times_the_batch_mean_of_the_demonstrations_margins():
    rng = np.random.default_rng(0)
    demo = np.arange(16) % 4 == 0  # 4 of 16 are demonstrations
    batch = _batch(rng, demo=demo)
    net = NetConfig(hidden=[16])
    agents = []
    for lam in (0.0, 0.5):
        torch.manual_seed(3)
        agents.append(DQNAgent(AgentConfig(loss="mse", demo_margin=lam), net, (4,), 3))
    with torch.no_grad():
        q = agents[1].online(torch.as_tensor(batch.obs))
        term = 0.5 * (large_margin(q, torch.as_tensor(batch.action), 0.8) * torch.as_tensor(demo)).mean()
    assert term > 0
    plain, with_margin = (ag.learn(batch) for ag in agents)
    assert with_margin.loss == pytest.approx(plain.loss + float(term), rel=1e-5)
    np.testing.assert_allclose(with_margin.td_abs, plain.td_abs, rtol=1e-5)  # priorities: the TD part alone
    # a batch with no demonstration in it, or no flags at all: the plain loss
    torch.manual_seed(3)
    again = DQNAgent(AgentConfig(loss="mse", demo_margin=0.5), net, (4,), 3)
    torch.manual_seed(3)
    base = DQNAgent(AgentConfig(loss="mse"), net, (4,), 3)
    other = _batch(np.random.default_rng(1), demo=np.zeros(16, bool))
    assert again.learn(other).loss == pytest.approx(base.learn(other).loss, rel=1e-5)


def test_the_margin_alone_teaches_the_demonstrators_actions():
    rng = np.random.default_rng(2)
    batch = _batch(rng, n=32, demo=np.ones(32, bool))
    batch.reward[:] = 0.0
    batch.terminated[:] = True  # TD pulls every Q taken towards 0; the margin orders the actions
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(loss="mse", lr=3e-3, demo_margin=1.0, double=False), NetConfig(hidden=[64]),
                     (4,), 3)
    before = (agent.greedy(batch.obs) == batch.action).mean()
    for _ in range(400):
        agent.learn(batch)
    assert before < 0.6 and (agent.greedy(batch.obs) == batch.action).mean() == 1.0


@pytest.mark.parametrize("kind", [UniformReplay, PrioritizedReplay])
def test_the_replay_keeps_its_demonstration_flags_through_a_checkpoint(kind):
    rng = np.random.default_rng(0)
    r = kind(10, (2,), np.float32, 0.99, demo_flags=True)
    x = rng.normal(size=(4, 2)).astype(np.float32)
    r.add(x, np.zeros(4, np.int64), np.zeros(4, np.float32), x, np.zeros(4, bool), np.zeros(4, bool), demo=True)
    r.add(x[:3], np.zeros(3, np.int64), np.zeros(3, np.float32), x[:3], np.zeros(3, bool), np.zeros(3, bool))
    np.testing.assert_array_equal(r.gather(np.arange(7)).demo, [True] * 4 + [False] * 3)
    assert r.sample(5, rng).demo is not None
    back = kind(10, (2,), np.float32, 0.99, demo_flags=True)
    back.load_state_arrays(r.state_arrays())
    np.testing.assert_array_equal(back.gather(np.arange(7)).demo, r.gather(np.arange(7)).demo)
    r.add(x, np.zeros(4, np.int64), np.zeros(4, np.float32), x, np.zeros(4, bool), np.zeros(4, bool))  # wraps
    assert r.gather(np.arange(10)).demo.sum() == 3  # slot 0 was overwritten by an agent transition
    assert kind(10, (2,), np.float32, 0.99).gather(np.arange(0)).demo is None  # no flags: none read


def test_a_crowdnav_run_flags_its_demonstrations_and_learns_with_the_margin(tmp_path):
    from dqnlab.training import loop
    from dqnlab.training.parts import assemble

    cfg = load_config("crowdnav", ["env.num_envs=4", "train.total_steps=400", "train.learning_starts=100",
                                   "train.eval_every=100000", "train.eval_episodes=2", "replay.capacity=5000",
                                   "net.hidden=[32]", "replay.demonstrations=3", "agent.demo_margin=1.0"])
    (tmp_path / "r").mkdir()
    parts = assemble(cfg, tmp_path / "r", progress=False)
    loop.start(parts)
    n = len(parts.replay)
    assert n > 0 and parts.replay.demo[:n].all()
    summary = loop.loop(parts)
    assert summary["gradient_steps"] > 0 and summary["status"] == "finished"
    assert parts.replay.demo[: len(parts.replay)].sum() == n  # the agent's own are not flagged


def test_the_margin_is_refused_in_words_where_it_cannot_mean_anything():
    with pytest.raises(ConfigError, match=r"agent.demo_margin = 0.5 is a loss on demonstrations: set "
                                          r"replay.demonstrations"):
        load_config("crowdnav", ["agent.demo_margin=0.5"])
    with pytest.raises(ConfigError, match=r"agent.demo_margin with agent.distributional = 'c51'"):
        load_config("crowdnav-rainbow", ["agent.demo_margin=0.5", "replay.demonstrations=2"])
    with pytest.raises(ConfigError, match=r"agent.demo_margin"):
        load_config("crowdnav", ["agent.demo_margin=-1", "replay.demonstrations=2"])
    from dqnlab.population.members import check_members

    with pytest.raises(ConfigError, match=r"agent.demo_margin = 0.5, which populations do not train yet"):
        check_members([load_config("crowdnav", ["agent.demo_margin=0.5", "replay.demonstrations=2"])])
