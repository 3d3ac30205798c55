"""The stacked learner: member k of a PopulationAgent is the DQNAgent it was built from, step for step."""

import collections
import copy

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, ConfigError, NetConfig
from dqnlab.population.stacked import PopulationAgent
from dqnlab.replay import Batch

A = 3
# three members that differ in everything a stack lets them differ in
SETTINGS = [
    dict(lr=1e-3, double=True, loss="mse", max_grad_norm=10.0, target_update="hard", target_update_interval=2),
    dict(lr=5e-4, double=False, loss="huber", huber_delta=0.7, max_grad_norm=None, target_update="hard",
         target_update_interval=3),
    dict(lr=2e-3, double=True, loss="huber", huber_delta=1.0, max_grad_norm=0.05, target_update="polyak",
         tau=0.1, adam_eps=1e-6),
]
NETS = {
    "mlp": (dict(hidden=[16, 16]), (4,)),
    "mlp-tanh": (dict(hidden=[16], activation="tanh"), (4,)),
    # study 002's networks: the first hidden layer linear (closed form), and with elu (autograd through vmap)
    "mlp-linear-first": (dict(hidden=[16, 8, 8], activations=["linear", "relu", "tanh"]), (4,)),
    "mlp-linear-elu": (dict(hidden=[16, 8], activations=["linear", "elu"]), (4,)),
    "per-action": (dict(hidden=[16], head="per-action", head_hidden=[8]), (4,)),
    "dueling": (dict(hidden=[16], head="dueling", head_hidden=[8]), (4,)),
    "action-in-input": (dict(hidden=[16, 8], head="action-in-input"), (4,)),
    "cnn": (dict(name="cnn", cnn="small"), (2, 12, 12)),
    "conv1d": (dict(name="conv1d", conv1d_beams=8, conv1d_scans=2, conv1d_extra=3, conv1d_layers=[(4, 3, 2)],
                    hidden=[8]), (19,)),  # circular padding under vmap
}


def _agent(seed, net, obs_shape, optimizer="adam", weight_decay=0.0, **settings):
    torch.manual_seed(seed)
    return DQNAgent(AgentConfig(optimizer=optimizer, **settings), NetConfig(**net, weight_decay=weight_decay),
                    obs_shape, A)


def _members(net_name, optimizer="adam", settings=SETTINGS, seeds=(0, 1, 2)):
    net, obs_shape = NETS[net_name]
    decays = [0.0, 0.0, 1e-2]
    agents = [_agent(s, net, obs_shape, optimizer, decays[i % 3], **cfg)
              for i, (s, cfg) in enumerate(zip(seeds, settings, strict=True))]
    for agent in agents:  # targets unlike the online nets, so that Double DQN or not picks other actions
        with torch.no_grad():
            for t in agent.target.parameters():
                t.add_(torch.sin(torch.arange(t.numel(), dtype=torch.float32)).view_as(t) * 0.3)
    return agents


def _batch(rng, K, B, obs_shape):
    if len(obs_shape) == 3:
        obs = rng.integers(0, 256, size=(K, B, *obs_shape), dtype=np.uint8)
        next_obs = rng.integers(0, 256, size=(K, B, *obs_shape), dtype=np.uint8)
    else:
        obs = rng.normal(size=(K, B, *obs_shape)).astype(np.float32) * 2
        next_obs = rng.normal(size=(K, B, *obs_shape)).astype(np.float32) * 2
    return Batch(
        obs=obs, action=rng.integers(0, A, size=(K, B)), reward=rng.normal(size=(K, B)).astype(np.float32) * 3,
        discount=np.full((K, B), 0.97, np.float32), terminated=rng.random((K, B)) < 0.3, next_obs=next_obs,
        weights=(rng.random((K, B)) + 0.5).astype(np.float32), indices=np.zeros((K, B), np.int64))


def _member_batch(b: Batch, k: int) -> Batch:
    return Batch(obs=b.obs[k], action=b.action[k], reward=b.reward[k], discount=b.discount[k],
                 terminated=b.terminated[k], next_obs=b.next_obs[k], weights=b.weights[k],
                 indices=np.arange(b.action.shape[1]))


def _assert_same(single: DQNAgent, pop: PopulationAgent, k: int, atol=2e-5):
    """Member k's weights, target, optimizer state and update count equal the single agent's."""
    probe = _scrambled_copy(single)
    pop.export_member(k, probe)
    assert probe.updates == single.updates
    for a, b in zip(single.online.parameters(), probe.online.parameters(), strict=True):
        torch.testing.assert_close(a, b, atol=atol, rtol=1e-4)
    for a, b in zip(single.target.parameters(), probe.target.parameters(), strict=True):
        torch.testing.assert_close(a, b, atol=atol, rtol=1e-4)
    sd_a, sd_b = single.optimizer.state_dict(), probe.optimizer.state_dict()
    assert sd_a["param_groups"] == sd_b["param_groups"]
    assert sd_a["state"].keys() == sd_b["state"].keys()
    for i, slot in sd_a["state"].items():
        assert slot.keys() == sd_b["state"][i].keys()
        for key, value in slot.items():
            other = sd_b["state"][i][key]
            assert value.device == other.device and value.dtype == other.dtype, key
            torch.testing.assert_close(value, other, atol=atol, rtol=1e-4)


def _scrambled_copy(agent: DQNAgent) -> DQNAgent:
    """An agent of the same construction with other weights, no optimizer state and no updates, to export into."""
    other = copy.deepcopy(agent)
    with torch.no_grad():
        for p in [*other.online.parameters(), *other.target.parameters()]:
            p.fill_(7.0)
    other.optimizer.state = collections.defaultdict(dict)
    other.updates = -1
    return other


def _run_side_by_side(net_name, optimizer="adam", steps=6, B=16, settings=SETTINGS):
    singles = _members(net_name, optimizer, settings)
    pop = PopulationAgent(_members(net_name, optimizer, settings))
    rng = np.random.default_rng(7)
    obs_shape = NETS[net_name][1]
    for _ in range(steps):
        b = _batch(rng, 3, B, obs_shape)
        info = pop.learn(b)
        for k, single in enumerate(singles):
            single_info = single.learn(_member_batch(b, k))
            np.testing.assert_allclose(info.loss[k], single_info.loss, rtol=1e-4, atol=1e-6)
            np.testing.assert_allclose(info.td_error[k].numpy(), single_info.td_error.numpy(), rtol=1e-4,
                                       atol=1e-4)
    for k, single in enumerate(singles):
        _assert_same(single, pop, k)
    assert list(pop.updates) == [steps] * 3
    return singles, pop


@pytest.mark.parametrize("net_name", list(NETS))
def test_members_learn_as_their_single_agents(net_name):
    singles, pop = _run_side_by_side(net_name)
    assert pop._closed_form == (net_name in ("mlp", "mlp-tanh", "mlp-linear-first"))
    # the targets moved as each member's rule says: interval 2 and 3 after 6 steps copied, polyak in between
    for k in (0, 1):
        for p, t in zip(singles[k].online.parameters(), singles[k].target.parameters(), strict=True):
            assert torch.equal(p, t)


def test_episode_target_copies_follow_each_members_episodes():
    """agent.target_update = episode: a member's target is copied when it ended an episode, as its single
    agent's; a hard-interval member beside it is left to its own rule."""
    settings = [dict(target_update="episode"), dict(target_update="episode", double=False),
                dict(target_update="hard", target_update_interval=1000)]
    singles = _members("mlp-linear-first", settings=settings)
    pop = PopulationAgent(_members("mlp-linear-first", settings=settings))
    before = [torch.cat([t.reshape(-1) for t in a.target.parameters()]).clone() for a in singles]
    rng = np.random.default_rng(3)
    for counts in ([0, 0, 0], [1, 0, 1], [0, 2, 0], [0, 0, 0]):
        b = _batch(rng, 3, 8, (4,))
        pop.learn(b)
        pop.episodes_ended(counts)
        for k, single in enumerate(singles):
            single.learn(_member_batch(b, k))
            single.episodes_ended(counts[k])
    for k, single in enumerate(singles):
        _assert_same(single, pop, k)
    after = [torch.cat([t.reshape(-1) for t in a.target.parameters()]) for a in singles]
    assert not torch.equal(after[0], before[0]) and not torch.equal(after[1], before[1])
    assert torch.equal(after[2], before[2]), "a hard-interval member ignores the episodes"


# Munchausen members beside a plain one, each with its own alpha, tau and clip (Vieillard et al. 2020)
MUNCHAUSEN = [
    dict(lr=1e-3, double=False, loss="mse", munchausen=True, target_update_interval=2),
    dict(lr=5e-4, double=True, loss="huber", huber_delta=0.7, target_update_interval=3),
    dict(lr=2e-3, double=False, loss="huber", munchausen=True, munchausen_alpha=0.5, munchausen_tau=0.3,
         munchausen_clip=-0.2, target_update="polyak", tau=0.1),
]


@pytest.mark.parametrize("net_name", ["mlp", "dueling"])
@pytest.mark.parametrize("which", ["some", "all"])
def test_munchausen_members_learn_as_their_single_agents(net_name, which):
    settings = MUNCHAUSEN if which == "some" else [MUNCHAUSEN[0], MUNCHAUSEN[2], MUNCHAUSEN[0]]
    _, pop = _run_side_by_side(net_name, settings=settings)
    assert pop._munchausen == which


def test_rmsprop_members_learn_as_their_single_agents():
    _run_side_by_side("mlp", optimizer="rmsprop")
    _run_side_by_side("dueling", optimizer="rmsprop", steps=3)


def test_q_values_and_act_consume_each_rng_like_the_single_agent():
    singles = _members("mlp")
    pop = PopulationAgent(_members("mlp"))
    obs = np.random.default_rng(3).normal(size=(3, 5, 4)).astype(np.float32)
    q = pop.q_values(obs)
    assert q.shape == (3, 5, A)
    for k, single in enumerate(singles):
        np.testing.assert_allclose(q[k], single.q_values(obs[k]), rtol=1e-5, atol=1e-6)
    eps = np.array([0.0, 0.5, 1.0])
    for with_values in (False, True):
        rngs = [np.random.default_rng(100 + k) for k in range(3)]
        twins = [np.random.default_rng(100 + k) for k in range(3)]
        for _ in range(4):
            actions, values = pop.act(obs, eps, rngs, with_values=with_values)
            assert actions.shape == (3, 5)
            for k, single in enumerate(singles):
                if with_values:
                    a, v = single.act_with_values(obs[k], eps[k], twins[k])
                    np.testing.assert_allclose(values[k], v, rtol=1e-5, atol=1e-6)
                else:
                    a = single.act(obs[k], eps[k], twins[k])
                    assert values is None
                np.testing.assert_array_equal(actions[k], a)
        for k in range(3):  # every generator stands where the single run's does
            assert rngs[k].random() == twins[k].random()


def test_a_single_agent_continues_from_an_exported_member():
    _continue_from_export()


def test_without_torchs_fused_adam(monkeypatch):
    """The stacked Adam of torch.optim's formulas (where torch has no fused kernel) gives the same numbers,
    members at different step counts included."""
    from dqnlab.agent import ops

    monkeypatch.setitem(ops.PRIVATE, "_fused_adam_", None)
    _, pop = _run_side_by_side("mlp")
    assert pop._fused_groups is None
    _continue_from_export()


def _continue_from_export():
    net, obs_shape = NETS["mlp"]
    pop = PopulationAgent(_members("mlp"))
    reference = PopulationAgent(_members("mlp"))
    rng = np.random.default_rng(11)
    batches = [_batch(rng, 3, 16, obs_shape) for _ in range(7)]
    for b in batches[:4]:
        pop.learn(b)
        reference.learn(b)
    k = 1
    torch.manual_seed(999)  # different weights: export must overwrite all of them
    single = DQNAgent(AgentConfig(**SETTINGS[k]), NetConfig(**net), obs_shape, A)
    assert not single.optimizer.state
    pop.export_member(k, single)
    assert single.updates == 4 and single.optimizer.state
    for b in batches[4:]:
        single.learn(_member_batch(b, k))
        reference.learn(b)
    _assert_same(single, reference, k)
    # and back: a population member imported from the single agent goes on like it
    pop.import_member(k, single)
    _assert_same(single, pop, k, atol=0)
    b = batches[0]
    pop.learn(b)
    single.learn(_member_batch(b, k))
    _assert_same(single, pop, k)


def test_export_import_round_trip_is_exact():
    pop = PopulationAgent(_members("dueling"))
    rng = np.random.default_rng(5)
    for _ in range(3):
        pop.learn(_batch(rng, 3, 8, NETS["dueling"][1]))
    online, target = pop.online.clone(), pop.target.clone()
    moments = {key: m.clone() for key, m in pop.moments.items()}
    fresh = _members("dueling")
    for k in range(3):
        pop.export_member(k, fresh[k])
    other = PopulationAgent(fresh)
    assert torch.equal(other.online, online) and torch.equal(other.target, target)
    for key in moments:
        assert torch.equal(other.moments[key], moments[key])
    assert list(other.updates) == [3, 3, 3] and list(other.opt_steps) == [3.0, 3.0, 3.0]


def test_keep_drops_members_and_the_rest_go_on_unchanged():
    singles = _members("mlp")
    pop = PopulationAgent(_members("mlp"))
    rng = np.random.default_rng(2)
    for _ in range(2):
        b = _batch(rng, 3, 16, (4,))
        pop.learn(b)
        for k in range(3):
            singles[k].learn(_member_batch(b, k))
    pop.keep([2, 0])
    assert pop.K == 2 and list(pop.updates) == [2, 2]
    kept = [singles[2], singles[0]]
    for _ in range(3):
        b = _batch(rng, 2, 16, (4,))
        pop.learn(b)
        for k in range(2):
            kept[k].learn(_member_batch(b, k))
    for k in range(2):
        _assert_same(kept[k], pop, k)
    with pytest.raises(ValueError, match="distinct members"):
        pop.keep([0, 0])


@pytest.mark.parametrize("net_name", ["mlp", "per-action"])
def test_a_member_does_not_depend_on_the_others(net_name):
    obs_shape = NETS[net_name][1]
    alone = PopulationAgent(_members(net_name, settings=[SETTINGS[1]], seeds=(1,)))
    crowd = PopulationAgent(_members(net_name))
    rng = np.random.default_rng(4)
    for _ in range(4):
        b = _batch(rng, 3, 16, obs_shape)
        crowd.learn(b)
        mine = Batch(**{f: None if (v := getattr(b, f)) is None else v[1:2] for f in b.__dataclass_fields__})
        alone.learn(mine)
    # equal here bit for bit; a little room for BLAS kernels that block a batch of K otherwise than one of 1
    torch.testing.assert_close(crowd.online[1:2], alone.online, atol=1e-7, rtol=1e-6)
    torch.testing.assert_close(crowd.target[1:2], alone.target, atol=1e-7, rtol=1e-6)


def test_dropout_members_learn_and_act_without_dropout():
    net, obs_shape = dict(hidden=[32, 32], head="dueling", head_hidden=[8], dropout=0.5), (4,)
    members = []
    for s, cfg in zip((0, 1, 2), SETTINGS, strict=True):
        torch.manual_seed(s)
        members.append(DQNAgent(AgentConfig(**cfg), NetConfig(**net), obs_shape, A))
    pop = PopulationAgent(members)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, 6, 4)).astype(np.float32)
    q0 = pop.q_values(obs)
    np.testing.assert_array_equal(q0, pop.q_values(obs))  # deterministic: dropout is off
    for k in range(3):
        np.testing.assert_allclose(q0[k], members[k].q_values(obs[k]), rtol=1e-5, atol=1e-6)
    before = pop.online.clone()
    for _ in range(3):
        info = pop.learn(_batch(rng, 3, 16, obs_shape))
        assert info.loss.shape == (3,) and np.isfinite(info.loss).all()
        assert info.td_abs.shape == (3, 16) and np.isfinite(info.td_abs).all()
    assert torch.isfinite(pop.online).all() and not torch.equal(before, pop.online)


def test_incompatible_members_are_refused_in_words():
    a = _agent(0, dict(hidden=[16, 16]), (4,))
    b = _agent(1, dict(hidden=[16, 8]), (4,))
    with pytest.raises(ConfigError, match=r"share the network.*member 1 has parameter hidden.1.weight: "
                                          r"shape \[8, 16\]"):
        PopulationAgent([a, b])
    c = _agent(1, dict(hidden=[16, 16]), (4,), optimizer="rmsprop")
    with pytest.raises(ConfigError, match="agent.optimizer: member 0 has 'adam', member 1 has 'rmsprop'"):
        PopulationAgent([a, c])
    d = _agent(1, dict(hidden=[16, 16], activation="tanh"), (4,))
    with pytest.raises(ConfigError, match="activation=tanh"):
        PopulationAgent([a, d])
    pop = PopulationAgent([a])
    with pytest.raises(ConfigError, match="share the network"):
        pop.import_member(0, b)
    with pytest.raises(ConfigError, match="at least one member"):
        PopulationAgent([])
