"""Where torch lacks one of the private fast paths the learner uses (``dqnlab.agent.ops``), the public
fallback gives the same numbers: the same training steps, run both ways, end with the same weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dqnlab.agent import ops
from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, NetConfig
from dqnlab.replay import Batch


def _batches(n_steps, n, d, a, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        yield Batch(obs=rng.normal(size=(n, d)).astype(np.float32), action=rng.integers(0, a, n),
                    reward=rng.normal(size=n).astype(np.float32), discount=np.full(n, 0.97, np.float32),
                    terminated=rng.random(n) < 0.2, next_obs=rng.normal(size=(n, d)).astype(np.float32),
                    weights=(rng.random(n) + 0.5).astype(np.float32), indices=np.arange(n))


def _train(agent_cfg: AgentConfig, net_cfg: NetConfig) -> tuple[list[torch.Tensor], list[float], DQNAgent]:
    torch.manual_seed(0)
    agent = DQNAgent(agent_cfg, net_cfg, (6,), 3)
    losses = [agent.learn(b).loss for b in _batches(12, 32, 6, 3, seed=1)]
    return [t.detach().clone() for t in [*agent.online.parameters(), *agent.target.parameters()]], losses, agent


@pytest.mark.parametrize("agent_cfg", [
    AgentConfig(lr=1e-2, max_grad_norm=1.0, target_update="hard", target_update_interval=4),
    AgentConfig(lr=1e-2, max_grad_norm=None, target_update="polyak", tau=0.1, double=False, loss="mse"),
], ids=["hard-clipped", "polyak"])
@pytest.mark.parametrize("net", [dict(hidden=[16, 16]), dict(hidden=[16], activation="tanh"),
                                 dict(hidden=[16], head="dueling")], ids=["relu-mlp", "tanh-mlp", "dueling"])
def test_public_fallbacks_give_the_same_numbers(monkeypatch, agent_cfg, net):
    fast_weights, fast_losses, fast = _train(agent_cfg, NetConfig(**net))
    assert fast._adam_fast is not None or not ops.has_fused_adam()  # the fast path really ran
    monkeypatch.setattr(ops, "PRIVATE", {name: None for name in ops.PRIVATE})
    slow_weights, slow_losses, slow = _train(agent_cfg, NetConfig(**net))
    assert slow._adam_fast is None and not slow.optimizer.param_groups[0].get("fused")
    np.testing.assert_allclose(slow_losses, fast_losses, rtol=1e-5)
    for a, b in zip(fast_weights, slow_weights, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_each_fallback_alone_equals_its_private_op(monkeypatch):
    g = torch.Generator().manual_seed(0)
    xs = [torch.randn(5, 3, generator=g), torch.randn(7, generator=g)]
    ys = [torch.randn(5, 3, generator=g), torch.randn(7, generator=g)]
    out = torch.relu(torch.randn(4, 6, generator=g))
    grad = torch.randn(4, 6, generator=g)

    def run_all():
        a, b = [x.clone() for x in xs], [x.clone() for x in xs]
        ops.div_(a, torch.tensor(3.0))
        ops.add_(b, 1.0)
        c = [x.clone() for x in xs]
        ops.lerp_(c, ys, 0.25)
        d = [x.clone() for x in xs]
        ops.copy_(d, ys)
        return [*ops.norms(xs), *a, *b, *c, *d, ops.relu_backward(grad, out)]

    fast = run_all()
    monkeypatch.setattr(ops, "PRIVATE", {name: None for name in ops.PRIVATE})
    for f, s in zip(fast, run_all(), strict=True):
        torch.testing.assert_close(f, s, rtol=1e-6, atol=0)


def test_without_gymnasiums_private_attributes_a_snapshot_falls_back_to_fresh_episodes():
    """Where a Gymnasium release lacks the private attributes snapshots read, ``capture`` returns None (a
    resume then starts fresh episodes, as for any environment it does not know) instead of failing."""
    from dqnlab.config import load_config
    from dqnlab.envs import make_vec_env, snapshot

    envs = make_vec_env(load_config("cartpole", ["env.id=Acrobot-v1", "env.num_envs=2",
                                                 "env.vectorization=sync"]).env)
    try:
        envs.reset(seed=0)
        assert snapshot.capture(envs) is not None
        base = envs.unwrapped
        saved = base._autoreset_envs
        del base._autoreset_envs
        assert snapshot.capture(envs) is None
        base._autoreset_envs = saved
        time_limit = next(w for w in snapshot._wrappers(base.envs[0]) if hasattr(w, "_elapsed_steps"))
        del time_limit._elapsed_steps
        assert snapshot.capture(envs) is None
    finally:
        envs.close()
