"""The Bellman target and losses against hand-computed numbers."""

import torch

from dqnlab.agent.targets import elementwise_loss, loss_grad, td_target, weighted_loss


def test_td_target_dqn_and_double():
    reward = torch.tensor([1.0, 0.5, 2.0])
    discount = torch.tensor([0.9, 0.9, 0.5])
    terminated = torch.tensor([False, True, False])
    next_q_target = torch.tensor([[1.0, 3.0], [10.0, 20.0], [4.0, -2.0]])
    next_q_online = torch.tensor([[5.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    # DQN: max of the target net: 1 + 0.9*3 = 3.7; terminal: 0.5; 2 + 0.5*4 = 4
    y = td_target(reward, discount, terminated, next_q_target)
    assert torch.allclose(y, torch.tensor([3.7, 0.5, 4.0]))
    # Double: the online net picks (0, 1, 1), the target rates: 1 + 0.9*1 = 1.9; 0.5; 2 + 0.5*(-2) = 1
    y2 = td_target(reward, discount, terminated, next_q_target, next_q_online)
    assert torch.allclose(y2, torch.tensor([1.9, 0.5, 1.0]))


def test_truncation_still_bootstraps():
    # A time-limit end is not a termination: the value of the last state is kept.
    y = td_target(torch.tensor([1.0]), torch.tensor([0.99]), torch.tensor([False]), torch.tensor([[100.0, 50.0]]))
    assert torch.allclose(y, torch.tensor([100.0]))


def test_losses():
    pred = torch.tensor([0.0, 0.0, 3.0])
    target = torch.tensor([0.5, 3.0, 3.0])
    assert torch.allclose(elementwise_loss(pred, target, "mse"), torch.tensor([0.25, 9.0, 0.0]))
    # Huber with delta 1: 0.5 * 0.5^2 = 0.125; |3| > 1: 1 * (3 - 0.5) = 2.5
    assert torch.allclose(elementwise_loss(pred, target, "huber"), torch.tensor([0.125, 2.5, 0.0]))


def test_loss_grad_is_the_derivative_of_the_loss():
    pred = torch.tensor([0.0, 0.0, 3.0, -2.0], requires_grad=True)
    target = torch.tensor([0.5, 3.0, 3.0, 0.2])
    for kind in ("mse", "huber"):
        (g,) = torch.autograd.grad(elementwise_loss(pred, target, kind, 1.5).sum(), pred)
        assert torch.allclose(loss_grad(pred.detach(), target, kind, 1.5), g)


def test_weighted_loss_uses_the_weights():
    per = torch.tensor([1.0, 4.0])
    assert float(weighted_loss(per, torch.tensor([1.0, 0.5]))) == 1.5
