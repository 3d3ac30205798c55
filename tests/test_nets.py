"""Every network and head, on vector and pixel observations; the studies' named networks; dropout and L2."""

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import NET_PRESETS, AgentConfig, ConfigError, NetConfig, load_config
from dqnlab.nets import build_qnet
from dqnlab.nets.heads import PerActionHead

VECTOR_HEADS = ["shared", "per-action", "action-in-input", "dueling"]


@pytest.mark.parametrize("head", VECTOR_HEADS)
@pytest.mark.parametrize("dropout", [0.0, 0.3])
def test_mlp_heads_map_obs_to_q(head, dropout):
    net = build_qnet(NetConfig(head=head, hidden=[16, 8], head_hidden=[6], dropout=dropout), (4,), 3)
    q = net(torch.randn(7, 4))
    assert q.shape == (7, 3) and q.dtype == torch.float32 and torch.isfinite(q).all()


@pytest.mark.parametrize("head", ["shared", "per-action", "dueling"])
@pytest.mark.parametrize("kind, shape", [("nature", (4, 84, 84)), ("small", (1, 40, 40)), ("small", (36, 36))])
def test_cnn_heads_on_uint8_pixels(head, kind, shape):
    net = build_qnet(NetConfig(name="cnn", cnn=kind, head=head, head_hidden=[32]), shape, 6)
    pixels = torch.randint(0, 256, (2, *shape), dtype=torch.uint8)
    q = net(pixels)
    assert q.shape == (2, 6) and q.dtype == torch.float32 and torch.isfinite(q).all()
    # scaled inside: uint8 255 and float 1.0 are the same picture
    torch.testing.assert_close(net(torch.full((1, *shape), 255, dtype=torch.uint8)), net(torch.ones(1, *shape)))


@pytest.mark.parametrize("name", list(NET_PRESETS))
def test_named_networks(name):
    cfg = NetConfig(name=name)
    shape = {"cnn": (4, 84, 84), "conv1d": (3 * 100 + 5,)}.get(cfg.family, (4,))
    q = build_qnet(cfg, shape, 2)(torch.zeros(3, *shape))
    assert q.shape == (3, 2)


def test_named_network_widths_are_the_studies():
    assert NetConfig(name="study2-c").hidden == [12, 24, 48, 24, 12] and NetConfig(name="study2-c").dropout == 0.2
    heads = NetConfig(name="study0-heads")
    assert heads.hidden == [10, 10] and heads.head == "per-action" and heads.head_hidden == [10]
    assert NetConfig(name="study3-lidar").hidden == [300, 300] and NetConfig(name="study3-lidar").weight_decay > 0
    b = NetConfig(name="study2-b", hidden=[32, 16])
    assert b.hidden == [32, 16] and b.activations == ["linear", "relu"], "fields beside the name override it"


def test_set_net_name_replaces_the_presets_network():
    cfg = load_config("cartpole", ["net.name=study2-b"])
    assert cfg.net.hidden == [24, 24] and cfg.net.name == "study2-b"
    cfg = load_config("cartpole", ["net.name=study2-b", "net.hidden=[8, 8]"])
    assert cfg.net.hidden == [8, 8]


def test_unknown_network_name_lists_the_allowed():
    with pytest.raises(ConfigError, match="study2-b"):
        load_config("cartpole", ["net.name=resnet"])


def test_per_action_head_moves_only_the_taken_actions_head_and_the_trunk():
    torch.manual_seed(0)
    net = build_qnet(NetConfig(name="study0-heads"), (4,), 3)
    q = net(torch.randn(16, 4))
    q[:, 1].pow(2).mean().backward()  # a loss on action 1 only
    head = net.head
    assert isinstance(head, PerActionHead)
    for w in [*head.weights, *head.biases]:
        assert w.grad[1].abs().sum() > 0
        assert w.grad[0].abs().sum() == 0 and w.grad[2].abs().sum() == 0
    assert all(p.grad.abs().sum() > 0 for p in net.trunk.parameters())


def test_action_in_input_rates_each_action_from_its_one_hot():
    torch.manual_seed(0)
    net = build_qnet(NetConfig(name="study0-in-input"), (4,), 2)
    obs = torch.randn(5, 4)
    q = net(obs)
    for a in range(2):  # the same as feeding [s, one_hot(a)] through the body by hand
        x = torch.cat([obs, torch.nn.functional.one_hot(torch.full((5,), a), 2).float()], dim=1)
        torch.testing.assert_close(q[:, a], net.out(net.body(x)).squeeze(1))


def test_dropout_is_off_when_acting_and_on_while_learning():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(), NetConfig(name="study2-c"), (4,), 2)
    assert not agent._closed_form and agent._has_modes
    obs = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32)
    np.testing.assert_array_equal(agent.q_values(obs), agent.q_values(obs))
    agent.online.eval()
    with torch.no_grad():
        eval_q = agent.online(torch.as_tensor(obs)).numpy()
    agent.online.train()
    np.testing.assert_allclose(agent.q_values(obs), eval_q, rtol=1e-6)
    with torch.no_grad():
        assert not torch.equal(agent.online(torch.as_tensor(obs)), agent.online(torch.as_tensor(obs)))


def test_l2_weight_decay_reaches_the_optimizer():
    agent = DQNAgent(AgentConfig(), NetConfig(name="study3-lidar"), (100,), 21)
    assert agent.optimizer.param_groups[0]["weight_decay"] == NetConfig(name="study3-lidar").weight_decay


@pytest.mark.parametrize("name", ["study0-heads", "study0-in-input", "study2-c", "mlp"])
def test_every_network_trains_a_few_steps(name, tmp_path):
    from dqnlab.training.run import run

    cfg = load_config("cartpole", [f"net.name={name}", "train.total_steps=1500", "train.learning_starts=200",
                                   "train.stop_threshold=null", "train.stop_after_evals=null"])
    s = run(cfg, tmp_path / "r", progress=False).summary
    assert s["status"] == "finished" and s["gradient_steps"] > 0


def test_cnn_on_vector_observations_is_a_config_error(tmp_path):
    from dqnlab.training.run import run

    with pytest.raises(ConfigError, match="image observations"):
        run(load_config("cartpole", ["net.name=nature-cnn"]), tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists()


def _set(layer, weight, bias):
    with torch.no_grad():
        layer.weight.copy_(torch.tensor(weight))
        layer.bias.copy_(torch.tensor(bias))


@pytest.mark.parametrize("dropout", [0.0, 0.2])  # the plain MLP, and the trunk-and-head network (eval mode)
def test_a_linear_first_layer_by_hand(dropout):
    """2 inputs -> 2 -> 2 -> 1: h1 = W1 x + b1 (linear), h2 = relu(W2 h1 + b2), q = W3 h2 + b3."""
    net = build_qnet(NetConfig(hidden=[2, 2], activations=["linear", "relu"], dropout=dropout), (2,), 1).eval()
    layers = list(net.hidden) + [net.out] if dropout == 0 else list(net.trunk.layers) + [net.head.out]
    _set(layers[0], [[1.0, -1.0], [2.0, 0.0]], [0.0, -3.0])  # x = (1, 2): h1 = (-1, -1), kept negative
    _set(layers[1], [[-1.0, 0.0], [0.0, 1.0]], [0.5, 0.0])  # W2 h1 + b2 = (1.5, -1): relu -> (1.5, 0)
    _set(layers[2], [[2.0, 5.0]], [1.0])  # q = 3 + 0 + 1
    assert net(torch.tensor([[1.0, 2.0]])).item() == pytest.approx(4.0)
    all_relu = build_qnet(NetConfig(hidden=[2, 2], dropout=dropout), (2,), 1).eval()
    all_relu.load_state_dict(net.state_dict())
    # relu on the first layer too: h1 = (0, 0), h2 = relu(0.5, 0) = (0.5, 0), q = 1 + 1
    assert all_relu(torch.tensor([[1.0, 2.0]])).item() == pytest.approx(2.0)


def test_study2s_networks_as_the_text_and_the_code_give_them():
    a = NetConfig(name="study2-a")
    assert a.hidden == [24] and a.layer_activations == ["linear"]  # one linear hidden layer: an affine network
    net = build_qnet(a, (4,), 2)
    x1, x2 = torch.randn(1, 4), torch.randn(1, 4)
    torch.testing.assert_close(net(0.3 * x1 + 0.7 * x2), 0.3 * net(x1) + 0.7 * net(x2))
    c = NetConfig(name="study2-c")
    assert c.hidden == [12, 24, 48, 24, 12] and c.dropout == 0.2 and c.layer_activations[0] == "linear"
    code_c = NetConfig(name="study2code-c")
    assert code_c.hidden == [24, 36, 48, 36, 24] and code_c.dropout == 0.0
    assert code_c.layer_activations == ["linear", "relu", "relu", "relu", "relu"]
    assert NetConfig(name="study2code-b").layer_activations == ["linear", "relu"]
    assert NetConfig(hidden=[8, 8], activation="tanh").layer_activations == ["tanh", "tanh"]


def test_bad_activations_are_refused_in_words():
    with pytest.raises(ValueError, match=r"net.activations = \['linear'\]: one per net.hidden layer.*has 2"):
        NetConfig(hidden=[8, 8], activations=["linear"])
    with pytest.raises(ValueError, match="net.family = 'cnn' has none"):
        NetConfig(name="cnn", activations=["relu"], hidden=[8])
    with pytest.raises(ConfigError, match=r"net.activations.0 = 'sigmoid'.*'linear'"):
        load_config("cartpole", ["net.activations=[sigmoid, relu]"])
    with pytest.raises(ConfigError, match=r"net.hidden = \[32\] has 1 layers, and net.name = 'study2-b' gives "
                                          r"net.activations = \['linear', 'relu'\]"):
        load_config("cartpole", ["net.name=study2-b", "net.hidden=[32]"])
    assert load_config("cartpole", ["net.name=study2-b", "net.hidden=[32]", "net.activations=null"]).net.hidden == [32]
