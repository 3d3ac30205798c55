"""Closed-form gradients of the DQN loss for a plain MLP Q-network (``nets.mlp.MLPQNet``).

For the small networks DQN uses on vector observations, autograd's bookkeeping costs several times the arithmetic:
a 4-64-64-2 network spends most of a gradient step building and walking the graph. This module computes the same
loss and the same parameter gradients with a dozen matrix products, no graph, and hands them to the optimizer as
``.grad``. ``tests/test_mlp_grad.py`` checks it against autograd, and ``DQNAgent`` uses it only where it applies
(an MLPQNet whose hidden layers are relu, tanh or linear, in any mix: net.activations); every other network takes
the autograd path.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

from dqnlab.agent import ops
from dqnlab.agent.targets import elementwise_loss, loss_grad, td_target, weighted_loss
from dqnlab.nets.mlp import MLPQNet
from dqnlab.nets.mlp import linear as _identity

SUPPORTED_ACTIVATIONS = ("relu", "tanh", "linear")
# the same numbers as torch.relu / torch.tanh, one allocation less a layer
_IN_PLACE = {"relu": torch.relu_, "tanh": torch.tanh_, "linear": _identity}


def supports(net: torch.nn.Module) -> bool:
    return type(net) is MLPQNet and all(name in SUPPORTED_ACTIVATIONS for name in net.activation_names)


def layer_tensors(net: MLPQNet) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(weight (out, in), bias (out,)) of every layer, input to output."""
    return [(layer.weight, layer.bias) for layer in (*net.hidden, net.out)]


def linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x W^T + b; with a leading member axis (x (K, B, in), W (K, out, in), b (K, out)) one batched product."""
    if x.dim() == 2:
        return F.linear(x, weight, bias)
    return torch.baddbmm(bias.unsqueeze(-2), x, weight.transpose(-1, -2))


def forward_keep(layers: list[tuple[torch.Tensor, torch.Tensor]], kinds: Sequence[str], x: torch.Tensor
                 ) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Q-values and the input of every layer (x, h1, h2, ...), post-activation; ``kinds``: each hidden layer's
    activation (relu, tanh or linear). Shapes (B, ...) or, for stacked weights, (K, B, ...)."""
    inputs = [x]
    for (weight, bias), kind in zip(layers[:-1], kinds, strict=True):
        x = _IN_PLACE[kind](linear(x, weight, bias))
        inputs.append(x)
    return linear(x, *layers[-1]), inputs


def _forward_keep(net: MLPQNet, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """forward_keep of one network (F.linear on its layers straight: this runs every gradient step)."""
    inputs = [x]
    for layer, kind in zip(net.hidden, net.activation_names, strict=True):
        x = _IN_PLACE[kind](F.linear(x, layer.weight, layer.bias))
        inputs.append(x)
    return F.linear(x, net.out.weight, net.out.bias), inputs


def mlp_grads(
    layers: list[tuple[torch.Tensor, torch.Tensor]], kinds: Sequence[str], inputs: list[torch.Tensor], n_rows: int,
    dq: torch.Tensor,
) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """(Under no_grad.) Backpropagate dL/dq (n_rows, A) through the layers whose inputs were kept: the (weight,
    bias) gradients of every layer, input to output; ``kinds``: each hidden layer's activation (relu, tanh or
    linear). With stacked weights every shape has a leading member axis.

    ``inputs`` may hold more rows than ``n_rows`` (the next observations of a joint pass); only the first
    ``n_rows`` carry gradient."""
    grads: list[tuple[torch.Tensor, torch.Tensor]] = []
    stacked = dq.dim() == 3  # bmm / mm straight: matmul's dispatch costs more than these small products
    g = dq
    for i in range(len(layers) - 1, -1, -1):
        weight = layers[i][0]
        a = inputs[i][:, :n_rows] if stacked else inputs[i][:n_rows]
        grads.append((torch.bmm(g.transpose(1, 2), a) if stacked else g.t().mm(a), g.sum(-2)))
        if i == 0:
            break
        g = torch.bmm(g, weight) if stacked else g.mm(weight)
        # the derivative of hidden layer i-1's activation, from its output a (relu: pass where a > 0, in one op)
        kind = kinds[i - 1]
        if kind == "relu":
            g = ops.relu_backward(g, a)
        elif kind == "tanh":
            g = g * (1 - a * a)
    grads.reverse()
    return grads


def set_mlp_grads(
    net: MLPQNet, inputs: list[torch.Tensor], n_rows: int, dq: torch.Tensor
) -> None:
    """(Under no_grad.) Backpropagate dL/dq (n_rows, A) through the layers whose inputs were kept, writing
    each parameter's .grad."""
    layers = [*net.hidden, net.out]
    grads = mlp_grads([(m.weight, m.bias) for m in layers], net.activation_names, inputs, n_rows, dq)
    for layer, (gw, gb) in zip(layers, grads, strict=True):
        layer.weight.grad = gw
        layer.bias.grad = gb


@torch.no_grad()
def mlp_dqn_step(
    online: MLPQNet,
    target: torch.nn.Module,
    obs: torch.Tensor,
    action: torch.Tensor,
    reward: torch.Tensor,
    discount: torch.Tensor,
    terminated: torch.Tensor,
    next_obs: torch.Tensor,
    weights: torch.Tensor,
    double: bool,
    loss: str,
    huber_delta: float,
    next_mask: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The weighted mean DQN loss and TD errors (y - Q(s, a)); the gradients are left in online's ``.grad``."""
    q_taken, y = mlp_dqn_grads(online, target, obs, action, reward, discount, terminated, next_obs, weights,
                               double, loss, huber_delta, next_mask)
    return weighted_loss(elementwise_loss(q_taken, y, loss, huber_delta), weights), y - q_taken


@torch.no_grad()
def mlp_dqn_grads(
    online: MLPQNet,
    target: torch.nn.Module,
    obs: torch.Tensor,
    action: torch.Tensor,
    reward: torch.Tensor,
    discount: torch.Tensor,
    terminated: torch.Tensor,
    next_obs: torch.Tensor,
    weights: torch.Tensor,
    double: bool,
    loss: str,
    huber_delta: float,
    next_mask: torch.Tensor | None = None,
    y: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The gradients of the weighted mean DQN loss, left in online's ``.grad``; returns Q(s, a) and the target y,
    from which the loss and the TD errors follow (``mlp_dqn_step``; the agent computes them only when read).
    ``next_mask``: the next states' legal actions (``td_target``), or None. ``y`` given (a target the caller
    computed, Munchausen's) replaces the Bellman target."""
    n = obs.shape[0]
    obs = obs.float().flatten(1)
    next_obs_f = next_obs.float().flatten(1)
    if double:
        q_all, inputs = _forward_keep(online, torch.cat([obs, next_obs_f]))
        q, next_q_online = q_all[:n], q_all[n:]
    else:
        q, inputs = _forward_keep(online, obs)
        next_q_online = None
    if y is None:
        y = td_target(reward, discount, terminated, target(next_obs), next_q_online, next_mask)
    idx = action.unsqueeze(1)
    q_taken = q.gather(1, idx).squeeze(1)
    dlast = loss_grad(q_taken, y, loss, huber_delta)  # d elementwise_loss / d q_taken
    dq = torch.zeros_like(q).scatter_(1, idx, (dlast * weights).unsqueeze(1).div_(n))
    set_mlp_grads(online, inputs, n, dq)
    return q_taken, y
