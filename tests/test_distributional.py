"""Distributional values: the C51 projection, the quantile Huber loss and IQN's embedding against numbers computed
by hand; the networks' shapes and means; the learner's wiring (Double DQN, priorities); config errors; exact
resume of an IQN run and a loaded policy's Q-values."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from dqnlab.agent.distributional import (
    SORTED_FROM,
    _QuantileHuber,
    _QuantileHuberSorted,
    c51_loss,
    c51_project,
    quantile_huber_loss,
)
from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, ConfigError, NetConfig, load_config, validate
from dqnlab.nets import build_qnet
from dqnlab.nets.distributional import (
    CategoricalQNet,
    ImplicitQuantileQNet,
    QuantileQNet,
    cosine_features,
    quantile_midpoints,
)
from dqnlab.nets.mlp import MLPQNet
from dqnlab.population.members import unstacked
from dqnlab.replay import UniformReplay

SUPPORT3 = torch.tensor([-1.0, 0.0, 1.0])
P3 = torch.tensor([[0.2, 0.3, 0.5]])


def _project(reward: float, discount: float, terminated: bool = False) -> torch.Tensor:
    return c51_project(P3, torch.tensor([reward]), torch.tensor([discount]), torch.tensor([terminated]), SUPPORT3)[0]


def test_c51_projection_on_three_atoms_by_hand():
    # Tz = 0.5 + 0.5 * [-1, 0, 1] = [0, 0.5, 1]: 0.2 onto atom 0; 0.3 split 0.15 / 0.15 between 0 and 1; 0.5 onto 1
    assert torch.allclose(_project(0.5, 0.5), torch.tensor([0.0, 0.35, 0.65]))
    # Tz = -0.3 + 0.9 z = [-1.2 (clipped to -1), -0.3, 0.6]: atom -1 gets 0.2 + 0.3 * 0.3; atom 0 gets
    # 0.3 * 0.7 + 0.5 * 0.4; atom 1 gets 0.5 * 0.6
    assert torch.allclose(_project(-0.3, 0.9), torch.tensor([0.29, 0.41, 0.30]))
    # terminated: every atom lands on r = 0.5, halfway between atoms 0 and 1
    assert torch.allclose(_project(0.5, 0.9, terminated=True), torch.tensor([0.0, 0.5, 0.5]))
    # beyond v_max everything is clipped onto the last atom
    assert torch.allclose(_project(2.0, 0.5), torch.tensor([0.0, 0.0, 1.0]))


def test_c51_projection_keeps_the_mass_and_the_mean_inside_the_support():
    g = torch.Generator().manual_seed(0)
    probs = torch.rand(16, 11, generator=g).softmax(-1)
    support = torch.linspace(-5, 5, 11)
    reward, discount = torch.rand(16, generator=g) - 0.5, torch.full((16,), 0.9)
    m = c51_project(probs, reward, discount, torch.zeros(16, dtype=torch.bool), support)
    assert torch.allclose(m.sum(-1), torch.ones(16))
    # no atom is clipped here, so the projection keeps the mean of r + gamma z exactly (linear interpolation)
    assert torch.allclose((m * support).sum(-1), reward + 0.9 * (probs * support).sum(-1), atol=1e-5)


def test_c51_cross_entropy_by_hand():
    # uniform prediction over 3 atoms: -sum m log(1/3) = log 3 for any target distribution
    loss = c51_loss(torch.zeros(1, 3), torch.tensor([[0.0, 0.35, 0.65]]))
    assert loss.item() == pytest.approx(np.log(3))
    # logits [0, ln 2, ln 2]: p = [0.2, 0.4, 0.4]; target [0, 0.5, 0.5]: -log 0.4
    loss = c51_loss(torch.tensor([[0.0, np.log(2), np.log(2)]]), torch.tensor([[0.0, 0.5, 0.5]]))
    assert loss.item() == pytest.approx(-np.log(0.4))


def test_quantile_huber_loss_and_its_gradient_by_hand():
    # quantiles 0 and 1 at fractions 0.25 and 0.75, target samples 0.5 and 3, kappa 1; u = target - pred:
    #   i = 0: u = 0.5, 3 (both >= 0, weight 0.25), huber 0.125, 2.5 -> 0.25 * 2.625 / 2 = 0.328125
    #   i = 1: u = -0.5 (weight |0.75 - 1| = 0.25, huber 0.125), 2 (weight 0.75, huber 1.5) -> 1.15625 / 2 = 0.578125
    pred = torch.tensor([[0.0, 1.0]], requires_grad=True)
    target, taus = torch.tensor([[0.5, 3.0]]), torch.tensor([0.25, 0.75])
    loss = quantile_huber_loss(pred, target, taus, kappa=1.0)
    assert loss.shape == (1,)
    assert loss.item() == pytest.approx(0.90625)
    # d/dpred_i = -mean_j weight_ij * clip(u_ij, -kappa, kappa) / kappa
    #   i = 0: -(0.25 * 0.5 + 0.25 * 1) / 2 = -0.1875;  i = 1: -(0.25 * -0.5 + 0.75 * 1) / 2 = -0.3125
    loss.sum().backward()
    assert torch.allclose(pred.grad, torch.tensor([[-0.1875, -0.3125]]))
    # kappa 2: huber_2 of 0.5, 3, -0.5, 2 is 0.125, 4, 0.125, 2; (0.25 * 4.125 / 2 + (0.03125 + 1.5) / 2) / 2
    loss2 = quantile_huber_loss(pred.detach(), target, taus, kappa=2.0)
    assert loss2.item() == pytest.approx(0.640625)
    # the sorted form (used for many pairs) gives the same numbers
    sorted_pred = pred.detach().clone().requires_grad_(True)
    loss = _QuantileHuberSorted.apply(sorted_pred, target, taus, 1.0)
    assert loss.item() == pytest.approx(0.90625)
    loss.sum().backward()
    assert torch.allclose(sorted_pred.grad, torch.tensor([[-0.1875, -0.3125]]))
    assert _QuantileHuberSorted.apply(pred.detach(), target, taus, 2.0).item() == pytest.approx(0.640625)


def _plain_quantile_huber(pred, target, taus, kappa):
    """The loss as the formula reads, for autograd to differentiate."""
    u = target.unsqueeze(-2) - pred.unsqueeze(-1)
    huber = torch.where(u.abs() <= kappa, 0.5 * u ** 2, kappa * (u.abs() - 0.5 * kappa))
    return ((taus.unsqueeze(-1) - (u < 0).float()).abs() * huber / kappa).mean(-1).sum(-1)


@pytest.mark.parametrize("form", [_QuantileHuber, _QuantileHuberSorted], ids=["pairs", "sorted"])
@pytest.mark.parametrize("n, m", [(7, 9), (64, 50)])
@pytest.mark.parametrize("kappa", [0.3, 1.0, 4.0])
def test_both_forms_of_the_quantile_huber_loss_match_autograd_of_the_formula(form, n, m, kappa):
    g = torch.Generator().manual_seed(0)
    pred = (torch.randn(5, n, generator=g) * 2).requires_grad_(True)
    target, taus = torch.randn(5, m, generator=g) * 2, torch.rand(5, n, generator=g)
    ties = pred.detach()  # targets exactly at theta, theta + kappa, theta - kappa
    target[:, 0], target[:, 1], target[:, 2] = ties[:, 0], ties[:, 1] + kappa, ties[:, 2] - kappa
    weights = torch.rand(5, generator=g)
    (weights * form.apply(pred, target, taus, kappa)).sum().backward()
    ref = pred.detach().clone().requires_grad_(True)
    (weights * _plain_quantile_huber(ref, target, taus, kappa)).sum().backward()
    assert torch.allclose(form.apply(pred.detach(), target, taus, kappa),
                          _plain_quantile_huber(ref.detach(), target, taus, kappa), rtol=1e-5, atol=1e-4)
    assert torch.allclose(pred.grad, ref.grad, atol=1e-6)


def test_quantile_huber_loss_takes_the_sorted_form_for_many_pairs():
    assert 7 * 9 < SORTED_FROM <= 64 * 50


def test_quantile_huber_loss_is_minimised_at_the_targets_quantiles():
    # many target samples 0..99: the loss at fraction 0.25 is least near the 25th sample
    target = torch.arange(100.0).unsqueeze(0)
    grid = torch.linspace(0, 99, 397)
    losses = torch.stack([quantile_huber_loss(torch.tensor([[v]]), target, torch.tensor([0.25]), 1.0)[0]
                          for v in grid])
    assert abs(grid[losses.argmin()].item() - 24.5) <= 1.0


def test_iqn_cosine_embedding_and_midpoints():
    feats = cosine_features(torch.tensor([[0.5, 0.0]]), 3)  # cos(pi * i * tau), i = 0, 1, 2
    assert feats.shape == (1, 2, 3)
    assert torch.allclose(feats[0, 0], torch.tensor([1.0, 0.0, -1.0]), atol=1e-6)
    assert torch.allclose(feats[0, 1], torch.ones(3))
    assert torch.allclose(quantile_midpoints(4), torch.tensor([0.125, 0.375, 0.625, 0.875]))


# ---------------------------------------------------------------- networks

HEADS = [{}, {"head": "dueling", "head_hidden": [8]}, {"head": "per-action", "head_hidden": [8]}]


@pytest.mark.parametrize("head", HEADS, ids=["shared", "dueling", "per-action"])
@pytest.mark.parametrize("family", ["mlp", "cnn"])
def test_every_network_gives_the_distribution_and_its_mean(head, family):
    obs_shape = (4,) if family == "mlp" else (2, 36, 36)
    net_cfg = NetConfig(name=family, hidden=[16, 16], cnn="small", **head)
    obs = torch.rand(5, *obs_shape)
    torch.manual_seed(0)
    c51 = build_qnet(net_cfg, obs_shape, 3, AgentConfig(distributional="c51", atoms=7, v_min=-2, v_max=4))
    assert isinstance(c51, CategoricalQNet)
    logits = c51.dist(obs)
    assert logits.shape == (5, 3, 7)
    assert torch.allclose(c51(obs), (logits.softmax(-1) * torch.linspace(-2, 4, 7)).sum(-1), atol=1e-6)
    qr = build_qnet(net_cfg, obs_shape, 3, AgentConfig(distributional="qr", quantiles=9))
    assert isinstance(qr, QuantileQNet) and qr.dist(obs).shape == (5, 3, 9)
    assert torch.allclose(qr(obs), qr.dist(obs).mean(-1))
    iqn = build_qnet(net_cfg, obs_shape, 3, AgentConfig(distributional="iqn", iqn_act_taus=4, iqn_embedding=8))
    assert isinstance(iqn, ImplicitQuantileQNet)
    taus = torch.rand(5, 6)
    assert iqn.dist(obs, taus).shape == (5, 3, 6)
    mid = quantile_midpoints(4).expand(5, -1)
    assert torch.allclose(iqn(obs), iqn.dist(obs, mid).mean(-1))
    # the quantile at a fraction depends on that fraction alone, not on the others sampled with it
    assert torch.allclose(iqn.dist(obs, taus)[..., :2], iqn.dist(obs, taus[:, :2]), atol=1e-6)


def test_distributional_dueling_mean_advantage_is_zero():
    net = build_qnet(NetConfig(hidden=[8], head="dueling", head_hidden=[8]), (4,), 3,
                     AgentConfig(distributional="qr", quantiles=5))
    obs = torch.rand(6, 4)
    value = net.head.value_out(net.head.value(net.trunk(obs)))  # [B, N]
    assert torch.allclose(net.dist(obs).mean(dim=1), value, atol=1e-6)


def test_plain_networks_are_unchanged_and_keep_the_closed_form_path():
    assert isinstance(build_qnet(NetConfig(), (4,), 2, AgentConfig()), MLPQNet)
    assert DQNAgent(AgentConfig(), NetConfig(), (4,), 2)._closed_form
    assert not DQNAgent(AgentConfig(distributional="qr"), NetConfig(), (4,), 2)._closed_form


# ---------------------------------------------------------------- the learner


def _batch(n: int = 32, seed: int = 0):
    rng = np.random.default_rng(seed)
    rb = UniformReplay(200, (4,), np.float32, 0.9)
    obs = rng.normal(size=(200, 4)).astype(np.float32)
    rb.add(obs, rng.integers(0, 3, 200), rng.normal(size=200).astype(np.float32), obs[::-1].copy(),
           rng.random(200) < 0.2, np.zeros(200, bool))
    return rb.sample(n, rng)


def _perturbed_agent(agent_cfg: AgentConfig) -> DQNAgent:
    torch.manual_seed(1)
    agent = DQNAgent(agent_cfg, NetConfig(hidden=[16]), (4,), 3)
    with torch.no_grad():  # the online net moves away from the target, so their argmaxes differ
        for p in agent.online.parameters():
            p.add_(torch.randn_like(p) * 0.5)
    return agent


@pytest.mark.parametrize("double", [True, False])
def test_c51_target_takes_the_action_of_the_online_net_with_double_and_the_target_nets_without(double):
    agent = _perturbed_agent(AgentConfig(distributional="c51", atoms=11, v_min=-3, v_max=3, double=double))
    b = _batch()
    t = {k: torch.as_tensor(np.array(getattr(b, k))) for k in ("obs", "next_obs", "reward", "discount")}
    term, action = torch.as_tensor(b.terminated), torch.as_tensor(b.action)
    with torch.no_grad():
        picker = agent.online if double else agent.target
        best = picker(t["next_obs"]).argmax(-1)
        other = (agent.target if double else agent.online)(t["next_obs"]).argmax(-1)
        assert (best != other).any()  # the test can tell the two apart
        probs = agent.target.dist(t["next_obs"]).softmax(-1)[torch.arange(32), best]
        m = c51_project(probs, t["reward"], t["discount"], term, agent.target.support)
        expected = c51_loss(agent.online.dist(t["obs"])[torch.arange(32), action], m)
    info = agent.learn(b)
    # the per-sample cross-entropy is what prioritized replay's priorities come from
    assert np.allclose(info.td_abs, expected.numpy(), atol=1e-5)
    assert info.loss == pytest.approx(float(expected.mean()), rel=1e-5)


def test_qr_per_sample_loss_uses_the_per_sample_discount():
    agent = _perturbed_agent(AgentConfig(distributional="qr", quantiles=8, double=True))
    b = _batch()
    t = {k: torch.as_tensor(np.array(getattr(b, k))) for k in ("obs", "next_obs", "reward", "discount")}
    discount = t["discount"].clone()
    discount[::2] = 0.5  # as n-step transitions carry gamma^k of their own
    b.discount = discount.numpy()
    term, action, rows = torch.as_tensor(b.terminated), torch.as_tensor(b.action), torch.arange(32)
    with torch.no_grad():
        best = agent.online(t["next_obs"]).argmax(-1)
        nxt = agent.target.dist(t["next_obs"])[rows, best]
        y = t["reward"].unsqueeze(-1) + torch.where(term, 0.0, discount).unsqueeze(-1) * nxt
        expected = quantile_huber_loss(agent.online.dist(t["obs"])[rows, action], y, quantile_midpoints(8), 1.0)
    assert np.allclose(agent.learn(b).td_abs, expected.numpy(), atol=1e-5)


def test_iqn_draws_its_fractions_from_the_agents_generator_only():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(distributional="iqn"), NetConfig(hidden=[16]), (4,), 3)
    state = agent.tau_generator.get_state()
    global_state = torch.get_rng_state()
    agent.learn(_batch())
    obs = np.random.default_rng(0).normal(size=(4, 4)).astype(np.float32)
    agent.act(obs, 0.0, np.random.default_rng(0))
    assert torch.equal(torch.get_rng_state(), global_state)
    assert not torch.equal(agent.tau_generator.get_state(), state)
    # greedy values (evaluation, reports) take fixed fractions: the same twice, no draw
    drawn = agent.tau_generator.get_state()
    assert np.array_equal(agent.q_values(obs), agent.q_values(obs))
    assert torch.equal(agent.tau_generator.get_state(), drawn)


def test_every_variant_learns_on_cnn_with_double_and_dueling():
    for kind in ("c51", "qr", "iqn"):
        torch.manual_seed(0)
        agent = DQNAgent(AgentConfig(distributional=kind, quantiles=16, iqn_taus=8, iqn_target_taus=8),
                         NetConfig(name="cnn", cnn="small", head="dueling"), (2, 36, 36), 3)
        rng = np.random.default_rng(0)
        rb = UniformReplay(64, (2, 36, 36), np.uint8, 0.99)
        obs = rng.integers(0, 255, size=(64, 2, 36, 36), dtype=np.uint8)
        rb.add(obs, rng.integers(0, 3, 64), np.ones(64, np.float32), obs, np.zeros(64, bool), np.zeros(64, bool))
        first = agent.learn(rb.sample(16, rng)).loss
        assert np.isfinite(first)
        assert agent.q_values(obs[:2]).shape == (2, 3)


# ---------------------------------------------------------------- config


@pytest.mark.parametrize("overrides, words", [
    ({"agent": {"distributional": "c51", "v_min": 5, "v_max": 5}}, "agent.v_min (5.0) must be < agent.v_max"),
    ({"agent": {"distributional": "c51", "loss": "mse"}}, "allowed: agent.loss = 'huber'"),
    ({"agent": {"distributional": "qr", "loss": "mse"}}, "quantile Huber loss"),
    ({"agent": {"distributional": "iqn"}, "net": {"head": "action-in-input"}}, "'action-in-input' is not supported"),
    ({"agent": {"distributional": "rainbow"}}, "agent.distributional"),
    ({"agent": {"distributional": "c51", "atoms": 1}}, "agent.atoms"),
])
def test_config_errors_name_the_field_and_what_is_allowed(overrides, words):
    with pytest.raises(ConfigError) as err:
        validate(overrides)
    assert words in str(err.value)


def test_populations_refuse_distributional_members_in_words():
    cfg = load_config("cartpole", ["agent.distributional=c51", "agent.loss=huber"])
    assert unstacked(cfg) == "agent.distributional = 'c51'"
    assert unstacked(load_config("cartpole")) is None


# ---------------------------------------------------------------- runs


def _resumed_equals_whole(tmp_path, overrides: list[str], generator: str) -> dict:
    """A run paused at step 1200 and resumed ends with the weights and the ``generator`` state of the same run
    uninterrupted."""
    from safetensors.torch import load_file

    from dqnlab.training.run import resume, run

    cfg = load_config("cartpole", [*overrides, "train.total_steps=2400", "train.learning_starts=500",
                                   "train.stop_threshold=null", "train.stop_after_evals=null",
                                   "train.eval_every=800", "train.eval_episodes=2",
                                   "train.checkpoint_every_episodes=25", "train.gradient_steps=8"])
    whole = run(cfg, tmp_path / "whole", progress=False).run_dir
    first = run(cfg, tmp_path / "parts", progress=False, pause_at=1200)
    assert first.summary["status"] == "interrupted"
    second = resume(tmp_path / "parts", progress=False)
    assert second.summary["status"] == "finished"

    def last(d):
        latest = json.loads((d / "checkpoints" / "latest.json").read_text())["checkpoint"]
        return d / "checkpoints" / latest

    a, b = (load_file(str(last(d) / "weights.safetensors")) for d in (whole, second.run_dir))
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), f"{k} differs after the resume"
    sa, sb = (load_file(str(last(d) / "state.safetensors")) for d in (whole, second.run_dir))
    assert torch.equal(sa[generator], sb[generator])
    return a


def test_paused_and_resumed_iqn_run_is_bit_for_bit_the_uninterrupted_one(tmp_path):
    _resumed_equals_whole(tmp_path, ["agent.distributional=iqn", "agent.loss=huber", "agent.iqn_taus=8",
                                     "agent.iqn_target_taus=8", "agent.iqn_act_taus=8"], "rng.taus")


def test_a_distributional_run_loads_as_a_policy_of_mean_q_values(tmp_path, tiny_overrides):
    from dqnlab.training.evaluate import load_policy
    from dqnlab.training.run import run

    cfg = load_config("cartpole", [*tiny_overrides, "agent.distributional=c51", "agent.loss=huber",
                                   "agent.v_min=0", "agent.v_max=50", "train.record_values=true"])
    result = run(cfg, tmp_path / "c51", progress=False)
    assert result.summary["status"] == "finished"
    policy = load_policy(result.run_dir)
    obs = np.zeros((3, 4), np.float32)
    q = policy.q_values(obs)
    assert q.shape == (3, 2) and np.all((q >= 0) & (q <= 50))
    assert (result.run_dir / "values.csv").is_file()


@pytest.mark.parametrize("combo", [
    ["agent.distributional=c51", "agent.v_min=0", "agent.v_max=50", "agent.target=nstep", "agent.n_step=3",
     "replay.kind=prioritized", "net.head=dueling", "net.head_hidden=[32]"],
    ["agent.distributional=qr", "agent.quantiles=16", "agent.target=mc", "net.head=per-action",
     "net.head_hidden=[16]", "agent.double=false"],
    ["agent.distributional=iqn", "agent.iqn_taus=8", "agent.iqn_target_taus=8", "replay.kind=prioritized",
     "net.name=study2-c", "agent.target_update=polyak"],
], ids=["c51-nstep-prioritized-dueling", "qr-mc-per-action", "iqn-prioritized-dropout-polyak"])
def test_distributional_variants_combine_with_the_rest(tmp_path, tiny_overrides, combo):
    cfg = load_config("cartpole", [*tiny_overrides, "agent.loss=huber", "train.gradient_steps=4", *combo])
    from dqnlab.training.run import run

    result = run(cfg, tmp_path / "r", progress=False)
    s = result.summary
    assert s["status"] == "finished" and s["env_steps"] >= 1500, s
    import csv

    with open(result.run_dir / "metrics.csv") as f:
        losses = [float(r["loss"]) for r in csv.DictReader(f) if r["loss"]]
    assert losses and np.all(np.isfinite(losses))


def test_greedy_of_mean_keeps_to_legal_actions_by_hand():
    from dqnlab.agent.distributional import greedy_of_mean

    values = torch.tensor([[[1.0, 1.0], [5.0, 7.0], [3.0, 3.0]]])  # means 1, 6, 3
    assert greedy_of_mean(values).tolist() == [1]
    assert greedy_of_mean(values, torch.tensor([[True, False, True]])).tolist() == [2]


def test_paused_and_resumed_rainbow_run_is_bit_for_bit_the_uninterrupted_one(tmp_path):
    """C51 on a noisy dueling head with n-step returns and prioritized replay: the noise generator and the replay's
    priorities come back from the checkpoint."""
    weights = _resumed_equals_whole(tmp_path, [
        "agent.distributional=c51", "agent.loss=huber", "agent.atoms=11", "agent.v_min=0", "agent.v_max=50",
        "net.noisy=true", "net.head=dueling", "agent.target=nstep", "replay.kind=prioritized", "explore.start=0",
        "explore.end=0"], "rng.noise")
    assert any("sigma" in k for k in weights)
