"""The conv1d network over LIDAR beams: its layout from the config and the observation's size, circular padding
(a turned scan gives turned features), every head, clear errors, a weights round trip through safetensors, and
the check against CrowdNav's own num_beams and lidar_history."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import load_file, save_file

from dqnlab.config import ConfigError, NetConfig, load_config
from dqnlab.nets import build_qnet
from dqnlab.nets.conv1d import Conv1dTrunk, layout
from dqnlab.training.run import check_config


@pytest.mark.parametrize("head", ["shared", "per-action", "dueling"])
def test_conv1d_maps_scans_and_features_to_q(head):
    cfg = NetConfig(name="lidar-conv1d", conv1d_scans=3, head=head, head_hidden=[16])
    net = build_qnet(cfg, (305,), 21)
    q = net(torch.randn(4, 305))
    assert q.shape == (4, 21) and q.dtype == torch.float32 and torch.isfinite(q).all()
    trunk = net.trunk
    assert isinstance(trunk, Conv1dTrunk)
    assert (trunk.beams, trunk.scans, trunk.extra) == (100, 3, 5)
    assert trunk.conv_features == 32 * 25  # 100 beams -> 50 -> 25 at stride 2, "same" circular padding
    assert [c.padding_mode for c in trunk.convs] == ["circular", "circular"]


def test_the_layout_comes_from_either_field_and_the_observation():
    assert layout(NetConfig(name="conv1d", conv1d_beams=100), (405,)) == (100, 4, 5)
    assert layout(NetConfig(name="conv1d", conv1d_scans=4), (405,)) == (100, 4, 5)
    assert layout(NetConfig(name="conv1d", conv1d_beams=10, conv1d_scans=2, conv1d_extra=0), (20,)) == (10, 2, 0)


@pytest.mark.parametrize("fields, shape, message", [
    (dict(), (305,), "net.conv1d_beams and net.conv1d_scans are both null"),
    (dict(conv1d_beams=100, conv1d_scans=4), (305,), r"4 x 100 \+ 5 does not make the 305 values"),
    (dict(conv1d_beams=100), (256,), r"None x 100 \+ 5 does not make the 256 values"),
    (dict(conv1d_beams=100), (3, 84, 84), "needs flat observations"),
    (dict(conv1d_beams=4, conv1d_layers=[(8, 3, 2)] * 4), (13,), "is down to 1 before the kernel of 3"),
])
def test_sizes_that_do_not_fit_are_errors_naming_the_fields(fields, shape, message):
    with pytest.raises(ValueError, match=message):
        build_qnet(NetConfig(name="conv1d", **fields), shape, 3)


def test_an_even_kernel_or_action_in_input_is_a_config_error():
    with pytest.raises(ValueError, match=r"net.conv1d_layers: \[32, 4, 2\] must be .*an odd kernel"):
        NetConfig(name="conv1d", conv1d_layers=[(32, 4, 2)])
    with pytest.raises(ValueError, match="action-in-input"):
        NetConfig(name="conv1d", head="action-in-input")


def test_circular_padding_turns_the_features_with_the_scan():
    torch.manual_seed(0)
    cfg = NetConfig(name="conv1d", conv1d_beams=24, conv1d_scans=2, conv1d_extra=0, conv1d_layers=[(4, 5, 1)],
                    hidden=[])
    trunk = Conv1dTrunk(cfg, (48,))
    scans = torch.rand(3, 2, 24)
    turned = torch.roll(scans, 5, dims=2)  # the robot turned by 5 beams: every scan turns the same way
    features = trunk(scans.reshape(3, 48)).view(3, 4, 24)
    features_turned = trunk(turned.reshape(3, 48)).view(3, 4, 24)
    torch.testing.assert_close(features_turned, torch.roll(features, 5, dims=2))  # zero padding would fail at 0


def test_weights_round_trip_through_safetensors(tmp_path):
    cfg = NetConfig(name="lidar-conv1d", head="dueling", head_hidden=[32])
    torch.manual_seed(1)
    a = build_qnet(cfg, (305,), 21)
    save_file(a.state_dict(), tmp_path / "w.safetensors")
    torch.manual_seed(2)
    b = build_qnet(cfg, (305,), 21)
    b.load_state_dict(load_file(tmp_path / "w.safetensors"))
    x = torch.randn(5, 305)
    torch.testing.assert_close(a(x), b(x))


def test_a_conv1d_net_must_read_crowdnavs_own_scans():
    # 2 scans of 150 beams make 305 values, as 3 of 100 do: the product alone would not catch it
    cfg = load_config("crowdnav-conv", ["env.kwargs.num_beams=150", "env.kwargs.lidar_history=2",
                                        "net.conv1d_scans=null", "env.num_envs=2"])
    with pytest.raises(ConfigError, match=r"reads 3 scans of 100 beams .* lidar_history = 2 scans of num_beams = "
                                          r"150; set net.conv1d_beams=150 net.conv1d_scans=2"):
        check_config(cfg)
    check_config(load_config("crowdnav-conv", ["env.num_envs=2"]))


def test_long_et_al_s_network_compresses_the_scans_before_the_goal_joins():
    """lidar-conv1d-long (Long et al. 2018): convolutions, 256 on the scans' features alone, then the 5 goal and
    velocity features join for the 128-unit layer; the default lidar-conv1d joins them to the 800 flat features."""
    net = build_qnet(NetConfig(name="lidar-conv1d-long"), (305,), 21)
    trunk = net.trunk
    assert [layer.in_features for layer in trunk.scan_dense.layers] == [32 * 25]
    assert [(layer.in_features, layer.out_features) for layer in trunk.dense.layers] == [(256 + 5, 128)]
    q = net(torch.randn(4, 305))
    assert q.shape == (4, 21) and torch.isfinite(q).all()
    # the goal features reach Q around the scan layer: changing them alone changes Q
    obs = torch.randn(1, 305)
    moved = obs.clone()
    moved[0, 300:] += 1.0
    assert not torch.allclose(net(obs), net(moved))
    plain = build_qnet(NetConfig(name="lidar-conv1d", conv1d_scans=3), (305,), 21).trunk
    assert len(plain.scan_dense.layers) == 0 and plain.dense.layers[0].in_features == 32 * 25 + 5
    with pytest.raises(ValueError, match=r"net.conv1d_dense = \[256, 0\]: every width must be at least 1"):
        NetConfig(name="conv1d", conv1d_dense=[256, 0])
