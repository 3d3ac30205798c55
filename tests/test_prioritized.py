"""The sum tree and proportional prioritized replay."""

import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.config import AgentConfig, NetConfig, load_config
from dqnlab.replay import PrioritizedReplay, SumTree


def test_sum_tree_totals_and_updates():
    tree = SumTree(5)  # padded to 8 leaves
    tree.update(np.arange(5), np.array([1.0, 2.0, 3.0, 4.0, 5.0]))
    assert tree.total == 15.0
    tree.update(np.array([1, 1, 4]), np.array([7.0, 0.5, 0.0]))  # duplicates: the last wins
    assert tree.total == pytest.approx(1 + 0.5 + 3 + 4 + 0)
    np.testing.assert_allclose(tree.priorities(np.arange(5)), [1, 0.5, 3, 4, 0])


def test_sum_tree_find_maps_mass_to_slots():
    tree = SumTree(4)
    tree.update(np.arange(4), np.array([1.0, 0.0, 2.0, 1.0]))
    # cumulative ranges: [0,1) -> 0, (slot 1 empty), [1,3) -> 2, [3,4) -> 3
    np.testing.assert_array_equal(tree.find(np.array([0.0, 0.99, 1.0, 2.9, 3.0, 3.99])), [0, 0, 2, 2, 3, 3])


def _filled(n=4, **kw):
    rb = PrioritizedReplay(16, (2,), np.float32, gamma=0.9, **kw)
    obs = np.arange(n * 2, dtype=np.float32).reshape(n, 2)
    rb.add(obs, np.zeros(n, np.int64), np.zeros(n, np.float32), obs, np.zeros(n, bool), np.zeros(n, bool))
    return rb


def test_sampling_proportions_follow_the_priorities():
    rb = _filled(4, alpha=1.0, eps=1e-9)
    rb.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    rng = np.random.default_rng(0)
    counts = np.bincount(np.concatenate([rb.sample(64, rng).indices for _ in range(400)]), minlength=4)
    share = counts / counts.sum()
    np.testing.assert_allclose(share, [0.1, 0.2, 0.3, 0.4], atol=0.01)  # 25,600 draws


def test_alpha_flattens_the_priorities():
    rb = _filled(2, alpha=0.0)
    rb.update_priorities(np.arange(2), np.array([1.0, 100.0]))
    counts = np.bincount(rb.sample(10_000, np.random.default_rng(1)).indices, minlength=2)
    assert abs(counts[0] / 10_000 - 0.5) < 0.02


def test_new_transitions_enter_at_the_largest_priority():
    rb = _filled(4, alpha=1.0, eps=0.0)
    rb.update_priorities(np.arange(4), np.array([0.5, 9.0, 1.0, 2.0]))
    obs = np.zeros((1, 2), np.float32)
    rb.add(obs, np.zeros(1, np.int64), np.zeros(1, np.float32), obs, np.zeros(1, bool), np.zeros(1, bool))
    assert rb.tree.priorities(np.array([4]))[0] == pytest.approx(9.0)


def test_importance_weights_and_beta_annealing():
    rb = _filled(4, alpha=1.0, beta=0.5, eps=1e-9, beta_steps=10)
    rb.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    p_all = np.array([0.1, 0.2, 0.3, 0.4])
    for updates, beta in ((0, 0.5), (4, 0.7), (10, 1.0), (25, 1.0)):
        assert rb.beta(updates) == pytest.approx(beta)
        b = rb.sample(8, np.random.default_rng(2), updates)
        expected = (4 * p_all[b.indices]) ** -beta
        np.testing.assert_allclose(b.weights, expected / expected.max(), rtol=1e-6)
    # drawing batches moves nothing: beta is the update counter's, not the buffer's
    assert rb.beta(4) == pytest.approx(0.7)


def test_the_loss_uses_the_weights():
    torch.manual_seed(0)
    agent = DQNAgent(AgentConfig(loss="mse", double=False, max_grad_norm=None), NetConfig(hidden=[8]), (2,), 1)
    rb = _filled(4)
    b = rb.sample(4, np.random.default_rng(0))
    b.reward = np.array([1.0, 2.0, 3.0, 4.0], np.float32)
    b.weights = np.array([1.0, 0.0, 0.5, 0.0], np.float32)
    b.terminated = np.ones(4, bool)
    q = agent.q_values(b.obs)[np.arange(4), b.action]
    loss = agent.learn(b).loss
    assert loss == pytest.approx(np.mean(b.weights * (q - b.reward) ** 2), rel=1e-5)


def test_state_round_trip():
    rb = _filled(4, alpha=1.0)
    rb.update_priorities(np.arange(4), np.array([1.0, 2.0, 3.0, 4.0]))
    rb.sample(4, np.random.default_rng(0))
    other = PrioritizedReplay(16, (2,), np.float32, gamma=0.9, alpha=1.0)
    other.load_state_arrays(rb.state_arrays())
    np.testing.assert_allclose(other.tree.priorities(np.arange(4)), rb.tree.priorities(np.arange(4)))
    assert other.max_priority == rb.max_priority
    a, b = rb.sample(8, np.random.default_rng(5), 3), other.sample(8, np.random.default_rng(5), 3)
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_array_equal(a.weights, b.weights)


def test_a_prioritized_run_trains_and_resumes_exactly(tmp_path):
    import json

    from safetensors.torch import load_file

    from dqnlab.training.run import resume, run

    cfg = load_config("cartpole", ["replay.kind=prioritized", "train.total_steps=4000",
                                   "train.stop_threshold=null", "train.stop_after_evals=null"])
    whole = run(cfg, tmp_path / "whole", progress=False).run_dir
    run(cfg, tmp_path / "parts", progress=False, pause_at=2000)
    parts = resume(tmp_path / "parts", progress=False).run_dir

    def weights(d):
        name = json.loads((d / "checkpoints" / "latest.json").read_text())["checkpoint"]
        return load_file(str(d / "checkpoints" / name / "weights.safetensors"))

    wa, wb = weights(whole), weights(parts)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_a_resume_without_the_stored_replay_goes_on_at_the_beta_of_its_update_count(tmp_path, monkeypatch):
    import json

    from dqnlab.replay.prioritized import beta_at
    from dqnlab.training.run import resume, run

    cfg = load_config("cartpole", ["replay.kind=prioritized", "train.save_replay=false", "train.total_steps=3000",
                                   "train.learning_starts=200", "train.stop_threshold=null",
                                   "train.stop_after_evals=null", "train.eval_every=0"])
    first = run(cfg, tmp_path / "r", progress=False, pause_at=1500).summary
    assert first["gradient_steps"] > 0
    name = json.loads((tmp_path / "r" / "checkpoints" / "latest.json").read_text())["checkpoint"]
    meta = json.loads((tmp_path / "r" / "checkpoints" / name / "state.json").read_text())
    assert "replay" not in meta["npz"]
    seen = []
    real = PrioritizedReplay.sample

    def spy(self, batch_size, rng, updates=0):
        seen.append((updates, self.beta(updates)))
        return real(self, batch_size, rng, updates)

    monkeypatch.setattr(PrioritizedReplay, "sample", spy)
    resume(tmp_path / "r", progress=False)
    u, beta = seen[0]
    assert u == meta["updates"] > 0  # the refilled buffer's first batch: the counter goes on where it was
    assert beta == pytest.approx(beta_at(cfg.replay.beta, meta["updates"], (3000 - 200) // cfg.train.train_freq
                                         * cfg.train.gradient_steps)) and beta > cfg.replay.beta
    assert [s[0] for s in seen] == list(range(u, u + len(seen)))
