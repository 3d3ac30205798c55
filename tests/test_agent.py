"""The agent's moving parts: target updates, optimizers, acting."""

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, NetConfig
from dqnlab.replay import Batch


def _batch(n=16, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 4)).astype(np.float32)
    return Batch(obs=obs, action=rng.integers(0, 2, n), reward=np.ones(n, np.float32),
                 discount=np.full(n, 0.99, np.float32), terminated=rng.random(n) < 0.1,
                 next_obs=obs + 0.1, weights=np.ones(n, np.float32), indices=np.arange(n))


def _flat(module):
    return torch.cat([p.detach().flatten() for p in module.parameters()])


def test_hard_target_copy_every_n_updates():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(target_update="hard", target_update_interval=3), NetConfig(hidden=[8]), (4,), 2)
    start = _flat(agent.target)
    agent.learn(_batch())
    agent.learn(_batch(seed=1))
    assert torch.equal(_flat(agent.target), start), "no copy before the 3rd update"
    agent.learn(_batch(seed=2))
    assert torch.equal(_flat(agent.target), _flat(agent.online))
    agent.learn(_batch(seed=3))
    assert not torch.equal(_flat(agent.target), _flat(agent.online))


def test_episode_target_copy_when_an_episode_ends_only():
    """agent.target_update = episode (study 002's code): gradient steps never copy; an ended episode does."""
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(target_update="episode", target_update_interval=1), NetConfig(hidden=[8]), (4,), 2)
    start = _flat(agent.target)
    for seed in range(3):
        agent.learn(_batch(seed=seed))
    assert torch.equal(_flat(agent.target), start), "no copy by gradient steps, whatever the interval"
    agent.episodes_ended(0)
    assert torch.equal(_flat(agent.target), start)
    agent.episodes_ended(2)
    assert torch.equal(_flat(agent.target), _flat(agent.online))
    hard = DQNAgent(AgentConfig(target_update="hard", target_update_interval=100), NetConfig(hidden=[8]), (4,), 2)
    hard.learn(_batch())
    before = _flat(hard.target)
    hard.episodes_ended(1)
    assert torch.equal(_flat(hard.target), before), "the other rules ignore the episodes"


def test_polyak_target_moves_by_tau():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(target_update="polyak", tau=0.25), NetConfig(hidden=[8]), (4,), 2)
    before = _flat(agent.target)
    agent.learn(_batch())
    online = _flat(agent.online)
    torch.testing.assert_close(_flat(agent.target), 0.75 * before + 0.25 * online)


@pytest.mark.parametrize("optimizer", ["adam", "rmsprop"])
@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_learning_lowers_the_loss_on_a_fixed_batch(optimizer, loss):
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(optimizer=optimizer, loss=loss, lr=1e-2, target_update_interval=10_000),
                     NetConfig(hidden=[32]), (4,), 2)
    b = _batch(64)
    first = agent.learn(b).loss
    for _ in range(200):
        last = agent.learn(b).loss
    assert last < 0.1 * first


def test_gradient_clipping_bounds_the_step():
    torch.manual_seed(0)
    cfg = AgentConfig(optimizer="rmsprop", lr=1e-3, max_grad_norm=1e-3, loss="mse")
    agent = DQNAgent(cfg, NetConfig(hidden=[8]), (4,), 2)
    b = _batch()
    b.reward[:] = 1e4  # huge errors
    agent.learn(b)
    norm = torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in agent._params]))
    assert norm <= 1e-3 * 1.001


def test_act_is_epsilon_greedy():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(), NetConfig(hidden=[8]), (4,), 3)
    obs = np.random.default_rng(0).normal(size=(500, 4)).astype(np.float32)
    greedy = agent.greedy(obs)
    rng = np.random.default_rng(1)
    np.testing.assert_array_equal(agent.act(obs, 0.0, rng), greedy)
    random = agent.act(obs, 1.0, rng)
    assert set(np.unique(random)) == {0, 1, 2}
    half = agent.act(obs, 0.5, rng)
    assert 0.55 < np.mean(half == greedy) < 0.8  # 0.5 greedy + 0.5 * 1/3 by chance
