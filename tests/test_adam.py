"""FusedAdam (agent/adam.py) is torch.optim.Adam(fused=True) without torch.optim: the same numbers bit for bit,
the same state_dict (so checkpoints read either way), and a training run that never imports torch's compiler."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from dqnlab.agent import adam, ops
from dqnlab.agent.adam import FusedAdam
from dqnlab.agent.dqn import DQNAgent, make_optimizer
from dqnlab.config import AgentConfig, NetConfig

pytestmark = pytest.mark.skipif(not ops.has_fused_adam(), reason="this torch has no fused Adam kernel")

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _params(seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(7, 5, generator=g).requires_grad_(True), torch.randn(7, generator=g).requires_grad_(True),
            torch.randn(3, 7, generator=g).requires_grad_(True)]


def _twins(weight_decay: float = 0.0):
    ours, theirs = _params(0), _params(0)
    return (ours, FusedAdam(ours, lr=3e-3, eps=1e-7, weight_decay=weight_decay),
            theirs, torch.optim.Adam(theirs, lr=3e-3, eps=1e-7, weight_decay=weight_decay, fused=True))


def _step_both(ours, opt, theirs, ref, g: torch.Generator, skip: int | None = None) -> None:
    for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        grad = None if i == skip else torch.randn(a.shape, generator=g)
        a.grad, b.grad = (None, None) if grad is None else (grad.clone(), grad.clone())
    opt.step()
    ref.step()


def _assert_same(ours, theirs) -> None:
    for a, b in zip(ours, theirs, strict=True):
        torch.testing.assert_close(a.detach(), b.detach(), rtol=0, atol=0)


@pytest.mark.parametrize("weight_decay", [0.0, 0.01])
def test_steps_equal_torch_fused_adam_bit_for_bit(weight_decay):
    ours, opt, theirs, ref = _twins(weight_decay)
    g = torch.Generator().manual_seed(1)
    for k in range(6):
        _step_both(ours, opt, theirs, ref, g, skip=2 if k == 0 else None)  # a parameter without a gradient
        _assert_same(ours, theirs)
    assert float(opt.state[ours[0]]["step"]) == 6 and float(opt.state[ours[2]]["step"]) == 5


def test_state_dict_is_torchs():
    ours, opt, theirs, ref = _twins(0.01)
    assert json.dumps(opt.state_dict()) == json.dumps(ref.state_dict())  # before any step: no state, same group
    g = torch.Generator().manual_seed(2)
    for _ in range(3):
        _step_both(ours, opt, theirs, ref, g)
    mine, torchs = opt.state_dict(), ref.state_dict()
    assert json.dumps(mine["param_groups"]) == json.dumps(torchs["param_groups"])
    assert list(mine["state"]) == list(torchs["state"])
    for i in torchs["state"]:
        assert list(mine["state"][i]) == list(torchs["state"][i])
        for key, value in torchs["state"][i].items():
            assert mine["state"][i][key].dtype == value.dtype
            torch.testing.assert_close(mine["state"][i][key], value, rtol=0, atol=0)


def test_states_load_across_and_go_on_identically():
    ours, opt, theirs, ref = _twins()
    g = torch.Generator().manual_seed(3)
    for _ in range(3):
        _step_both(ours, opt, theirs, ref, g)
    # swap the states: each optimizer continues from the other's state_dict (as a checkpoint written by either)
    theirs_sd, ours_sd = ref.state_dict(), opt.state_dict()
    cached = opt.state
    opt.load_state_dict(theirs_sd)
    ref.load_state_dict(ours_sd)
    assert opt.state is not cached  # the agent's cached kernel lists see a new state
    for _ in range(3):
        _step_both(ours, opt, theirs, ref, g)
        _assert_same(ours, theirs)


def test_load_state_dict_takes_the_saved_hyperparameters_and_refuses_what_it_cannot_run():
    ours, opt, theirs, ref = _twins()
    other = torch.optim.Adam(_params(0), lr=0.5, eps=1e-3, fused=True)
    opt.load_state_dict(other.state_dict())
    ref.load_state_dict(other.state_dict())
    assert opt.param_groups[0]["lr"] == ref.param_groups[0]["lr"] == 0.5
    assert opt.param_groups[0]["params"] is not None and opt.param_groups[0]["params"][0] is ours[0]
    with pytest.raises(ValueError, match="amsgrad=True"):
        opt.load_state_dict(torch.optim.Adam(_params(0), amsgrad=True).state_dict())
    with pytest.raises(ValueError, match="doesn't match the size"):
        opt.load_state_dict(torch.optim.Adam(_params(0)[:2], fused=True).state_dict())


def test_bad_hyperparameters_and_zero_grad():
    with pytest.raises(ValueError, match="learning rate"):
        FusedAdam(_params(0), lr=-1.0)
    with pytest.raises(ValueError, match="empty parameter list"):
        FusedAdam([], lr=1e-3)
    ps = _params(0)
    opt = FusedAdam(ps, lr=1e-3)
    for p in ps:
        p.grad = torch.ones_like(p)
    opt.zero_grad(set_to_none=False)
    assert all(p.grad is not None and not p.grad.any() for p in ps)
    opt.zero_grad()
    assert all(p.grad is None for p in ps)


def test_the_agent_uses_it_only_for_adam_where_the_kernel_applies():
    cfg = AgentConfig(lr=1e-3)
    assert isinstance(DQNAgent(cfg, NetConfig(hidden=[8]), (3,), 2).optimizer, FusedAdam)
    assert isinstance(DQNAgent(AgentConfig(optimizer="rmsprop"), NetConfig(hidden=[8]), (3,), 2).optimizer,
                      torch.optim.RMSprop)
    assert not adam.applies([torch.zeros(3, dtype=torch.int64)])
    assert isinstance(make_optimizer(cfg, [torch.zeros(3, dtype=torch.float64, requires_grad=True)]), FusedAdam)


def test_a_training_run_never_imports_torchs_compiler(tmp_path):
    """The whole train path (an autograd network too, and a checkpoint written and read) stays clear of
    torch._dynamo, which costs about a second to import."""
    code = (
        "import json, sys\n"
        "import numpy as np\n"
        "from dqnlab.agent.dqn import DQNAgent\n"
        "from dqnlab.config import AgentConfig, NetConfig\n"
        "from dqnlab.replay import Batch\n"
        "from dqnlab.training import checkpoint as ckpt\n"
        "rng = np.random.default_rng(0)\n"
        "b = Batch(obs=rng.normal(size=(8, 3)).astype(np.float32), action=rng.integers(0, 2, 8),\n"
        "          reward=np.ones(8, np.float32), discount=np.full(8, 0.9, np.float32), terminated=np.zeros(8, bool),\n"
        "          next_obs=rng.normal(size=(8, 3)).astype(np.float32), weights=np.ones(8, np.float32),\n"
        "          indices=np.arange(8))\n"
        "for net in (NetConfig(hidden=[8]), NetConfig(hidden=[8], head='dueling')):\n"
        "    agent = DQNAgent(AgentConfig(), net, (3,), 2)\n"
        "    for _ in range(3):\n"
        "        agent.learn(b)\n"
        "    tensors, meta = ckpt.optimizer_to_files(agent.optimizer)\n"
        "    ckpt.optimizer_from_files(agent.optimizer, tensors, json.loads(json.dumps(meta)))\n"
        "    agent.learn(b)\n"
        "print(json.dumps({m: m in sys.modules for m in ('torch._dynamo', 'sympy')}))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == {"torch._dynamo": False, "sympy": False}
