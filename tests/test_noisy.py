"""Noisy networks (Fortunato et al. 2018): the factorised noisy layer against its formulas, which layers become
noisy, noise off in evaluation, its generator, and a noisy run resumed bit for bit."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from dqnlab.agent import mlp_grad
from dqnlab.agent.dqn import DQNAgent
from dqnlab.agent.targets import td_target
from dqnlab.config import AgentConfig, ConfigError, NetConfig, load_config
from dqnlab.nets import build_qnet
from dqnlab.nets.noisy import NoisyLinear, clear_noise, noisy_layers, sample_noise, scale_noise
from dqnlab.population.members import check_members, with_seeds
from dqnlab.replay import UniformReplay
from dqnlab.training.evaluate import load_policy
from dqnlab.training.run import run
from resume_check import assert_same_records, assert_same_tensors, whole_and_resumed

E_ABS = math.sqrt(2 / math.pi)  # E|e| for e ~ N(0, 1): the variance of f(e) = sign(e) sqrt|e|


def _layer(seed=0, n_in=5, n_out=3, sigma0=0.5):
    torch.manual_seed(seed)
    layer = NoisyLinear(n_in, n_out, sigma0)
    with torch.no_grad():  # sigmas of different sizes, so the variance formula is tested entry by entry
        layer.weight_sigma.mul_(torch.linspace(0.5, 3.0, n_in * n_out).view(n_out, n_in))
        layer.bias_sigma.mul_(torch.tensor([0.2, 1.0, 4.0])[:n_out])
    return layer


def test_scale_noise_is_sign_sqrt_abs():
    e = torch.tensor([-4.0, -0.25, 0.0, 0.25, 9.0])
    torch.testing.assert_close(scale_noise(e), torch.tensor([-2.0, -0.5, 0.0, 0.5, 3.0]))


def test_init_ranges_are_the_papers_for_factorised_noise():
    torch.manual_seed(0)
    layer = NoisyLinear(400, 300, sigma0=0.5)
    bound = 1 / math.sqrt(400)
    for mu in (layer.weight_mu.detach(), layer.bias_mu.detach()):
        assert mu.abs().max() <= bound and mu.abs().max() > 0.95 * bound  # U[-1/sqrt(p), 1/sqrt(p)]
        assert abs(float(mu.mean())) < 0.05 * bound
    assert torch.all(layer.weight_sigma == 0.5 * bound) and torch.all(layer.bias_sigma == 0.5 * bound)
    assert torch.all(NoisyLinear(16, 2, sigma0=0.1).weight_sigma == 0.1 / 4)


def test_one_shared_draw_is_the_perturbed_weight_matrix():
    layer = _layer()
    g = torch.Generator().manual_seed(3)
    sample_noise(layer, g, rows=1)
    f_in, f_out = layer.noise_in[0], layer.noise_out[0]
    weight = layer.weight_mu + layer.weight_sigma * torch.outer(f_out, f_in)
    bias = layer.bias_mu + layer.bias_sigma * f_out
    x = torch.randn(7, 5)
    torch.testing.assert_close(layer(x), F.linear(x, weight, bias))
    # the draws are f(e) of N(0, 1) samples from the generator, eps_in then eps_out
    g2 = torch.Generator().manual_seed(3)
    torch.testing.assert_close(f_in, scale_noise(torch.randn(1, 5, generator=g2))[0])
    torch.testing.assert_close(f_out, scale_noise(torch.randn(1, 3, generator=g2))[0])


def test_output_mean_and_variance_over_noise_draws_match_the_formulas():
    layer = _layer()
    x = torch.tensor([0.5, -1.0, 2.0, 0.0, -3.0])
    n = 400_000
    sample_noise(layer, torch.Generator().manual_seed(0), rows=n)  # one independent draw per row
    with torch.no_grad():
        y = layer(x.expand(n, -1)).double()
    mean = layer.weight_mu.double() @ x.double() + layer.bias_mu.double()  # mu_W x + mu_b
    # Var y_j = E|e| (E|e| sum_i sigma_ji^2 x_i^2 + sigma_bj^2): f(e_out) multiplies both terms
    var = E_ABS * (E_ABS * (layer.weight_sigma.double() ** 2 @ x.double() ** 2) + layer.bias_sigma.double() ** 2)
    se_mean = (var / n).sqrt()
    assert torch.all((y.mean(0) - mean).abs() < 5 * se_mean), (y.mean(0), mean)
    torch.testing.assert_close(y.var(0), var.detach(), rtol=0.02, atol=0)


def test_without_noise_the_layer_is_its_mean_and_deterministic():
    layer = _layer()
    x = torch.randn(6, 5)
    expected = F.linear(x, layer.weight_mu, layer.bias_mu)
    torch.testing.assert_close(layer(x), expected, rtol=0, atol=0)
    sample_noise(layer, torch.Generator().manual_seed(1))
    assert not torch.allclose(layer(x), expected)
    clear_noise(layer)
    torch.testing.assert_close(layer(x), expected, rtol=0, atol=0)


def _linears(net):
    return sorted(name for name, m in net.named_modules() if type(m) is nn.Linear)


def _noisy(net):
    return sorted(name for name, m in net.named_modules() if isinstance(m, NoisyLinear))


def test_which_layers_become_noisy():
    shared = build_qnet(NetConfig(noisy=True), (4,), 2)
    assert _noisy(shared) == ["head.out"] and _linears(shared) == ["trunk.layers.0", "trunk.layers.1"]
    assert not mlp_grad.supports(shared) and not DQNAgent(AgentConfig(), NetConfig(noisy=True), (4,), 2)._closed_form
    dueling = build_qnet(NetConfig(noisy=True, head="dueling", head_hidden=[16]), (4,), 3)
    assert _noisy(dueling) == ["head.advantage.layers.0", "head.advantage_out", "head.value.layers.0",
                               "head.value_out"]
    cnn = build_qnet(NetConfig(name="cnn", cnn="small", noisy=True), (2, 32, 32), 4)
    assert _noisy(cnn) == ["head.out", "trunk.dense.0"]
    assert cnn(torch.zeros(3, 2, 32, 32, dtype=torch.uint8)).shape == (3, 4)
    assert noisy_layers(build_qnet(NetConfig(), (4,), 2)) == []


@pytest.mark.parametrize("head", ["per-action", "action-in-input"])
def test_noisy_with_a_head_it_cannot_make_noisy_is_refused_in_words(head):
    with pytest.raises(ConfigError, match=r"net.noisy = true .*net.head = '" + head + "'.*'shared', 'dueling'"):
        load_config("cartpole", ["net.noisy=true", f"net.head={head}"])
    with pytest.raises(ConfigError, match="noisy_sigma0"):
        load_config("cartpole", ["net.noisy=true", "net.noisy_sigma0=0"])


def _agent(**net):
    torch.manual_seed(0)
    return DQNAgent(AgentConfig(loss="mse"), NetConfig(hidden=[16], noisy=True, **net), (4,), 3)


def test_acting_resamples_noise_per_call_and_per_copy_evaluation_is_the_mean_network():
    agent = _agent()
    obs = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    rng = np.random.default_rng(0)
    q1, q2 = agent.q_values(obs), agent.q_values(obs)
    np.testing.assert_array_equal(q1, q2)
    with torch.no_grad():
        mean_net = agent.online.head.out
        h = agent.online.trunk(torch.as_tensor(obs))
        np.testing.assert_allclose(q1, F.linear(h, mean_net.weight_mu, mean_net.bias_mu).numpy(), rtol=1e-6)
    acts = [agent.act(obs, 0.0, rng) for _ in range(4)]
    assert any((a != acts[0]).any() for a in acts[1:])  # new noise each call
    assert any((a != q1.argmax(1)).any() for a in acts)  # and not the greedy policy
    # per copy: the same observation in every copy of one call gets different networks
    same = np.repeat(obs[:1], 256, axis=0)
    assert len(set(agent.act(same, 0.0, rng).tolist())) > 1
    # the mean network again afterwards (noise is cleared after every pass), and values report the mean's Q
    np.testing.assert_array_equal(agent.q_values(obs), q1)
    actions, q_taken = agent.act_with_values(obs, 0.0, rng)
    np.testing.assert_array_equal(q_taken, q1[np.arange(64), actions])


def _replay():
    rng = np.random.default_rng(0)
    rb = UniformReplay(1000, (4,), np.float32, 0.9)
    obs = rng.normal(size=(1000, 4)).astype(np.float32)
    rb.add(obs, rng.integers(0, 3, 1000), rng.normal(size=1000).astype(np.float32), obs[::-1].copy(),
           rng.random(1000) < 0.1, np.zeros(1000, bool))
    return rb


def test_learning_is_a_function_of_the_noise_generators_state():
    rb = _replay()
    batch = rb.sample(32, np.random.default_rng(1))
    a, b = _agent(), _agent()
    assert torch.equal(a.noise_generator.get_state(), b.noise_generator.get_state())
    la, lb = a.learn(batch).loss, b.learn(batch).loss
    assert la == lb
    c = _agent()
    c.noise_generator.manual_seed(12345)
    assert c.learn(batch).loss != la
    # Double DQN: three independent draws per batch (target on s', online on s, online on s'), each shared by the
    # batch: the online pass over s and s' together computes what two passes with those draws compute
    d, ref = _agent(), _agent()
    assert len(noisy_layers(d.online)) == 1
    with torch.no_grad():
        for p in ref.target.parameters():  # a target unlike the online net, so the pick matters
            p.add_(0.5)
        for p, q in zip(ref.target.parameters(), d.target.parameters(), strict=True):
            q.copy_(p)
    g = torch.Generator()
    g.set_state(d.noise_generator.get_state())
    t = {k: torch.as_tensor(v) for k, v in vars(batch).items() if k != "indices" and v is not None}
    draws = [[scale_noise(torch.randn(1, n, generator=g)) for n in (16, 3)] for _ in range(3)]
    with torch.no_grad():

        def q(net, x, noise):
            layer = net.head.out
            layer.noise_in, layer.noise_out = noise
            try:
                return net(x)
            finally:
                clear_noise(net)

        next_target = q(ref.target, t["next_obs"], draws[0])
        next_online = q(ref.online, t["next_obs"], draws[2])
        y = td_target(t["reward"], t["discount"], t["terminated"], next_target, next_online)
    q_obs = q(ref.online, t["obs"], draws[1]).gather(1, t["action"].long().unsqueeze(1)).squeeze(1)
    info = d.learn(batch)
    torch.testing.assert_close(info.td_error, y - q_obs.detach(), rtol=1e-5, atol=1e-5)
    assert torch.equal(g.get_state(), d.noise_generator.get_state())


def test_populations_refuse_noisy_nets_in_words():
    cfg = load_config("cartpole", ["net.noisy=true"])
    with pytest.raises(ConfigError, match="net.noisy = True, which populations do not train yet"):
        check_members(with_seeds(cfg, [0, 1]))


NOISY = ["net.noisy=true", "explore.start=0", "explore.end=0"]


def test_paused_and_resumed_noisy_run_is_bit_for_bit_the_uninterrupted_one(tmp_path):
    overrides = [*NOISY, "train.total_steps=3000", "train.stop_threshold=null", "train.stop_after_evals=null",
                 "train.checkpoint_every_episodes=10", "train.eval_episodes=3", "train.learning_starts=500"]
    whole, parts = whole_and_resumed(load_config("cartpole", overrides), tmp_path, pause_at=1500)
    assert "rng.noise" in assert_same_tensors(whole, parts, "state.safetensors")
    assert "online.head.out.weight_sigma" in assert_same_tensors(whole, parts)
    assert_same_records(whole, parts)
    # a policy loaded from the run plays the mean network, as the run's evaluations did
    obs = np.random.default_rng(0).normal(size=(32, 4)).astype(np.float32)
    policy = load_policy(whole)
    np.testing.assert_array_equal(policy.q_values(obs), policy.q_values(obs))


def test_noisy_combines_with_munchausen_prioritized_dueling_and_nstep(tmp_path, tiny_overrides):
    for name, extra in {"munchausen-prioritized": ["agent.munchausen=true", "agent.double=false",
                                                   "replay.kind=prioritized", "net.head=dueling",
                                                   "net.head_hidden=[32]"],
                        "nstep-double": ["agent.target=nstep", "agent.n_step=3"]}.items():
        cfg = load_config("cartpole", [*tiny_overrides, *NOISY, *extra, "train.total_steps=1000"])
        s = run(cfg, tmp_path / name, progress=False).summary
        assert s["status"] == "finished" and s["gradient_steps"] > 0, s  # a non-finite loss ends it "diverged"
