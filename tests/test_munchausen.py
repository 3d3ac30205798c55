"""Munchausen DQN (Vieillard et al. 2020): its target on a 2-action example computed by hand, its limits, the
config rules, and the closed-form learner against autograd with it."""

import math

import pytest
import torch

from dqnlab.agent import mlp_grad
from dqnlab.agent.dqn import DQNAgent
from dqnlab.agent.munchausen import munchausen_target, scaled_log_policy
from dqnlab.agent.targets import td_target
from dqnlab.config import AgentConfig, ConfigError, NetConfig, load_config
from dqnlab.population.members import check_members, with_seeds


def test_two_action_example_by_hand():
    # tau 1, alpha 0.9, l0 -1, discount 0.5.
    # sample 0: q_target(s) = [1, 0], a = 0: log pi(0|s) = 1 - log(e + 1) = -0.3132617; clip keeps it; bonus
    #   0.9 * -0.3132617 = -0.2819355. q_target(s') = [2, 2]: pi = [.5, .5], tau log pi = -log 2 each, soft value
    #   0.5 (2 + log 2) * 2 = 2.6931472; y = 1 - 0.2819355 + 0.5 * 2.6931472 = 2.0646381.
    # sample 1: same s, a = 1: log pi(1|s) = -1.3132617, clipped to -1; bonus -0.9; terminated: y = 0.5 - 0.9 = -0.4
    # sample 2: tau 1, q_target(s) = [0, log 3] (pi = [1/4, 3/4]), a = 1: log pi = log 3/4 = -0.2876821, bonus
    #   -0.2589139; q_target(s') = [0, log 3]: soft value = 1/4 (0 - log 1/4) + 3/4 (log 3 - log 3/4)
    #   = 0.3465736 + 0.75 log 4 = 0.3465736 + 1.0397208 = 1.3862944 (= log 4, the log-sum-exp);
    #   y = -1 - 0.2589139 + 0.5 * 1.3862944 = -0.5657667
    q = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, math.log(3)]])
    next_q = torch.tensor([[2.0, 2.0], [2.0, 2.0], [0.0, math.log(3)]])
    y = munchausen_target(reward=torch.tensor([1.0, 0.5, -1.0]), discount=torch.full((3,), 0.5),
                          terminated=torch.tensor([False, True, False]), action=torch.tensor([0, 1, 1]),
                          q_target=q, next_q_target=next_q, alpha=0.9, tau=1.0, clip=-1.0)
    torch.testing.assert_close(y, torch.tensor([2.0646381, -0.4, -0.5657667]))


def test_paper_temperature_example_by_hand():
    # tau 0.03, alpha 0.9: q_target(s) = [1, 0.97], a = 1: tau log pi(1|s) = 0.97 - 0.03 log(e^(1/0.03) +
    # e^(0.97/0.03)) = -0.03 log(1 + e) = -0.0393979 (the gap of 0.03 is one tau); bonus -0.0354581.
    # q_target(s') = [1, 0.97]: soft value = tau logsumexp(q/tau) = 1 + 0.03 log(1 + e^-1) = 1.0093979.
    # y = 0 - 0.0354581 + 0.99 * 1.0093979 = 0.9638458
    q = torch.tensor([[1.0, 0.97]])
    y = munchausen_target(torch.tensor([0.0]), torch.tensor([0.99]), torch.tensor([False]), torch.tensor([1]), q,
                          q, alpha=0.9, tau=0.03, clip=-1.0)
    torch.testing.assert_close(y, torch.tensor([0.9638458]))


def test_stable_for_small_tau_and_large_q():
    q = torch.tensor([[1000.0, 0.0], [-500.0, 500.0]])
    lp = scaled_log_policy(q, 0.03)
    assert torch.isfinite(lp).all()
    torch.testing.assert_close(lp, torch.tensor([[0.0, -1000.0], [-1000.0, 0.0]]))
    y = munchausen_target(torch.zeros(2), torch.ones(2), torch.tensor([False, False]), torch.tensor([1, 0]), q, q,
                          alpha=0.9, tau=0.03, clip=-1.0)
    torch.testing.assert_close(y, torch.tensor([1000.0 - 0.9, 500.0 - 0.9]))  # clip at l0, soft value -> max


def test_without_bonus_and_temperature_it_is_the_dqn_target():
    g = torch.Generator().manual_seed(0)
    q, next_q = torch.randn(50, 4, generator=g), torch.randn(50, 4, generator=g)
    reward, discount, term = torch.randn(50, generator=g), torch.full((50,), 0.9), torch.rand(50, generator=g) < .2
    y = munchausen_target(reward, discount, term, torch.zeros(50, dtype=torch.long), q, next_q, alpha=0.0,
                          tau=1e-4, clip=-1.0)
    torch.testing.assert_close(y, td_target(reward, discount, term, next_q), rtol=1e-4, atol=1e-3)


def test_config_rules_in_words():
    cfg = load_config("cartpole", ["agent.munchausen=true", "agent.double=false"])
    assert (cfg.agent.munchausen_alpha, cfg.agent.munchausen_tau, cfg.agent.munchausen_clip) == (0.9, 0.03, -1.0)
    with pytest.raises(ConfigError, match="set agent.double = false"):
        load_config("cartpole", ["agent.munchausen=true"])
    with pytest.raises(ConfigError, match="agent.target = 'nstep' .allowed with munchausen: 'td'"):
        load_config("cartpole", ["agent.munchausen=true", "agent.double=false", "agent.target=nstep"])
    with pytest.raises(ConfigError, match="munchausen_clip"):
        load_config("cartpole", ["agent.munchausen_clip=0.5"])
    check_members(with_seeds(cfg, [0, 1]))  # the stacked learner has it (tests/test_population_stacked.py)


@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_closed_form_munchausen_step_matches_autograd(loss):
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(loss=loss, double=False, munchausen=True, munchausen_tau=0.5), NetConfig(hidden=[16]),
                     (5,), 3)
    assert agent._closed_form
    with torch.no_grad():
        for p in agent.target.parameters():
            p.add_(torch.randn_like(p) * 0.3)
    g = torch.Generator().manual_seed(1)
    b = dict(obs=torch.randn(40, 5, generator=g), action=torch.randint(0, 3, (40,), generator=g),
             reward=torch.randn(40, generator=g), discount=torch.full((40,), 0.97),
             terminated=torch.rand(40, generator=g) < 0.3, next_obs=torch.randn(40, 5, generator=g),
             weights=torch.rand(40, generator=g) + 0.5)
    loss_ref, td_ref = agent._autograd_loss(**b)
    grads_ref = [p.grad.clone() for p in agent._params]
    with torch.no_grad():
        y_m = agent._munchausen_y(b["obs"], b["action"], b["reward"], b["discount"], b["terminated"], b["next_obs"])
        y_dqn = td_target(b["reward"], b["discount"], b["terminated"], agent.target(b["next_obs"]))
    assert not torch.allclose(y_m, y_dqn)  # the Munchausen target, not the Bellman one
    for p in agent._params:
        p.grad = None
    q_taken, y = mlp_grad.mlp_dqn_grads(agent.online, agent.target, b["obs"], b["action"], b["reward"],
                                        b["discount"], b["terminated"], b["next_obs"], b["weights"], False, loss, 1.0,
                                        y=y_m)
    torch.testing.assert_close(y - q_taken, td_ref, rtol=1e-5, atol=1e-5)
    for p, ref in zip(agent._params, grads_ref, strict=True):
        torch.testing.assert_close(p.grad, ref, rtol=1e-4, atol=1e-6)
