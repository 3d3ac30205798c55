"""The closed-form MLP gradients equal autograd's, for every case the fast path accepts."""

import numpy as np
import pytest
import torch

from dqnlab.agent import mlp_grad, ops
from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, NetConfig
from dqnlab.replay import Batch


def _batch(n, d, a, seed):
    g = torch.Generator().manual_seed(seed)
    return dict(
        obs=torch.randn(n, d, generator=g) * 2,
        action=torch.randint(0, a, (n,), generator=g),
        reward=torch.randn(n, generator=g) * 5,
        discount=torch.full((n,), 0.97),
        terminated=torch.rand(n, generator=g) < 0.3,
        next_obs=torch.randn(n, d, generator=g) * 2,
        weights=torch.rand(n, generator=g) + 0.5,
    )


def _per_layer(activation, hidden):
    """net.activations for the case: one name for all layers (None), study 002's linear first layer then relu,
    or linear, tanh and relu in turn."""
    if activation == "linear-first":
        return ["linear"] + ["relu"] * (len(hidden) - 1)
    if activation == "mixed":
        return [("linear", "tanh", "relu")[i % 3] for i in range(len(hidden))]
    return None


@pytest.mark.parametrize("activation", ["relu", "tanh", "linear-first", "mixed"])
@pytest.mark.parametrize("hidden", [[8], [16, 8], [32, 32, 16]])
@pytest.mark.parametrize("loss", ["mse", "huber"])
@pytest.mark.parametrize("double", [True, False])
def test_closed_form_matches_autograd(activation, hidden, loss, double):
    torch.manual_seed(0)
    acts = _per_layer(activation, hidden)
    net = NetConfig(hidden=hidden, activations=acts) if acts else NetConfig(hidden=hidden, activation=activation)
    agent = DQNAgent(AgentConfig(loss=loss, double=double, huber_delta=0.7), net, (5,), 3)
    assert agent._closed_form
    with torch.no_grad():  # a target net apart from the online one
        for p in agent.target.parameters():
            p.add_(torch.randn_like(p) * 0.1)
    b = _batch(40, 5, 3, seed=len(hidden))
    loss_ref, td_ref = agent._autograd_loss(**b)
    grads_ref = [p.grad.clone() for p in agent._params]
    for p in agent._params:
        p.grad = None
    loss_cf, td_cf = mlp_grad.mlp_dqn_step(agent.online, agent.target, double=double, loss=loss, huber_delta=0.7,
                                           **b)
    torch.testing.assert_close(loss_cf, loss_ref.detach(), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(td_cf, td_ref, rtol=1e-5, atol=1e-5)
    for p, ref in zip(agent._params, grads_ref, strict=True):
        torch.testing.assert_close(p.grad, ref, rtol=1e-4, atol=1e-6)


def test_fast_path_only_where_it_applies():
    assert not DQNAgent(AgentConfig(), NetConfig(activation="elu"), (4,), 2)._closed_form
    assert not DQNAgent(AgentConfig(), NetConfig(activations=["linear", "elu"]), (4,), 2)._closed_form
    assert DQNAgent(AgentConfig(), NetConfig(), (4,), 2)._closed_form
    assert DQNAgent(AgentConfig(), NetConfig(name="study2code-c"), (4,), 2)._closed_form


def _fast_step_with_grads(agent, ref, grads):
    """Give the agent's parameters and the reference copies the same gradients; step the agent's fast path."""
    for p, r, g in zip(agent._params, ref, grads, strict=True):
        p.grad, r.grad = g.clone(), g.clone()
    with torch.no_grad():
        agent._optimizer_step()


def test_direct_fused_adam_equals_torch_adam():
    torch.manual_seed(1)
    a = DQNAgent(AgentConfig(lr=1e-2, max_grad_norm=None), NetConfig(hidden=[16, 16]), (5,), 3)
    ref = [p.detach().clone().requires_grad_(True) for p in a._params]
    ref_opt = torch.optim.Adam(ref, lr=a.cfg.lr, eps=a.cfg.adam_eps, fused=ops.has_fused_adam() or None)
    for _ in range(5):
        _fast_step_with_grads(a, ref, [torch.randn_like(p) for p in ref])
        ref_opt.step()
        assert a._adam_fast is not None, "the fast path is ready after the first step"
        for p, r in zip(a._params, ref, strict=True):
            torch.testing.assert_close(p.detach(), r.detach(), rtol=0, atol=0)
    # a state loaded from a checkpoint replaces the cached lists
    a.optimizer.load_state_dict(ref_opt.state_dict())
    a._params[0].grad = torch.ones_like(a._params[0])
    for p in a._params[1:]:
        p.grad = torch.zeros_like(p)
    with torch.no_grad():
        a._optimizer_step()
    assert a._adam_fast is not None and a._adam_fast[0] is a.optimizer.state


def test_clipping_inside_the_fused_step_equals_clip_then_adam():
    torch.manual_seed(2)
    a = DQNAgent(AgentConfig(lr=1e-2, max_grad_norm=0.5), NetConfig(hidden=[16, 16]), (5,), 3)
    ref = [p.detach().clone().requires_grad_(True) for p in a._params]
    ref_opt = torch.optim.Adam(ref, lr=a.cfg.lr, eps=a.cfg.adam_eps, fused=ops.has_fused_adam() or None)
    for _ in range(6):
        _fast_step_with_grads(a, ref, [torch.randn_like(p) * 3 for p in ref])
        torch.nn.utils.clip_grad_norm_(ref, 0.5)
        ref_opt.step()
        for p, r in zip(a._params, ref, strict=True):
            torch.testing.assert_close(p.detach(), r.detach(), rtol=1e-5, atol=1e-7)
        clipped = torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in a._params]))
        assert clipped <= 0.5 * 1.0001


@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_the_reported_loss_and_td_errors_computed_when_read_are_those_of_the_step(loss):
    """DQNAgent.learn leaves the loss and the TD errors to be computed when read: the same numbers, bit for bit,
    as mlp_dqn_step's, read before or after later steps."""
    cfg, net = AgentConfig(loss=loss, huber_delta=0.7, lr=1e-2), NetConfig(hidden=[16, 16])
    torch.manual_seed(3)
    a = DQNAgent(cfg, net, (5,), 3)
    torch.manual_seed(3)
    ref = DQNAgent(cfg, net, (5,), 3)
    infos, expected = [], []
    for k in range(4):
        b = _batch(32, 5, 3, seed=10 + k)
        infos.append(a.learn(Batch(**{key: v.numpy() for key, v in b.items()}, indices=np.arange(32))))
        expected.append(mlp_grad.mlp_dqn_step(ref.online, ref.target, double=True, loss=loss, huber_delta=0.7, **b))
        with torch.no_grad():
            ref._optimizer_step()
            ref.updates += 1
            ref._update_target()
    for info, (loss_ref, td_ref) in zip(infos, expected, strict=True):
        assert torch.equal(info.loss_tensor, loss_ref) and info.loss == float(loss_ref)
        assert torch.equal(info.td_error, td_ref)
        np.testing.assert_array_equal(info.td_abs, td_ref.abs().numpy())
    for p, r in zip(a._params, ref._params, strict=True):
        assert torch.equal(p, r)
