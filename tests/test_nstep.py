"""n-step and Monte-Carlo folding against hand-computed returns; both train and resume exactly."""

import json

import numpy as np
import pytest
import torch

from dqnlab.config import load_config
from dqnlab.replay.nstep import NStepFolder, discounted_sums


def test_monte_carlo_returns_of_study_000():
    # gamma 0.9, an episode A, B, C, D ending at D with reward 0 on the last step
    np.testing.assert_allclose(discounted_sums(np.array([1.0, 1.0, 1.0, 0.0]), 0.9), [2.71, 1.9, 1.0, 0.0])


def _step(folder, t, r, term=False, trunc=False, valid=True):
    obs = np.array([[float(t)]], dtype=np.float32)
    return folder.push(obs, np.array([t % 2]), np.array([r], dtype=np.float32), obs + 1, np.array([term]),
                       np.array([trunc]), np.array([valid]))


def test_three_step_returns_with_a_termination_and_a_truncation_inside_the_window():
    g = 0.5
    f = NStepFolder(1, 3, g)
    assert _step(f, 0, 1.0) is None and _step(f, 1, 2.0) is None
    out = _step(f, 2, 4.0)  # the first window closes: 1 + 0.5*2 + 0.25*4 = 3
    np.testing.assert_allclose(out["reward"], [3.0])
    np.testing.assert_allclose(out["discount"], [g**3])
    assert out["obs"][0, 0] == 0 and out["next_obs"][0, 0] == 3 and not out["terminated"][0]
    out = _step(f, 3, 8.0, term=True)  # terminates: windows of 3, 2 and 1 steps, no bootstrap
    np.testing.assert_allclose(out["reward"], [2 + 0.5 * 4 + 0.25 * 8, 4 + 0.5 * 8, 8])
    np.testing.assert_allclose(out["discount"], [g**3, g**2, g])
    assert out["terminated"].all() and (out["next_obs"][:, 0] == 4).all()
    assert _step(f, 9, 0.0, valid=False) is None  # the autoreset step belongs to no episode
    _step(f, 10, 1.0)
    out = _step(f, 11, 1.0, trunc=True)  # a time limit: cut, and bootstrap from the last observation
    np.testing.assert_allclose(out["reward"], [1.5, 1.0])
    np.testing.assert_allclose(out["discount"], [g**2, g])
    assert not out["terminated"].any() and out["truncated"].all()


def test_monte_carlo_folder_stores_at_the_episode_end():
    f = NStepFolder(1, None, 0.9)
    for t, r in enumerate([1.0, 1.0, 1.0]):
        assert _step(f, t, r) is None
    out = _step(f, 3, 0.0, term=True)
    np.testing.assert_allclose(out["reward"], [2.71, 1.9, 1.0, 0.0], rtol=1e-6)
    assert out["terminated"].all()  # so the target is the return itself


def test_td_target_of_a_folded_batch_is_the_n_step_return():
    from dqnlab.agent.dqn import td_target

    y = td_target(torch.tensor([3.0]), torch.tensor([0.125]), torch.tensor([False]), torch.tensor([[8.0, 16.0]]))
    assert float(y) == pytest.approx(3.0 + 0.125 * 16.0)


@pytest.mark.parametrize("target", [["agent.target=nstep", "agent.n_step=3"], ["agent.target=mc"]])
def test_folded_runs_train_and_resume_exactly(tmp_path, target):
    from safetensors.torch import load_file

    from dqnlab.training.run import resume, run

    cfg = load_config("cartpole", [*target, "train.total_steps=4000", "train.stop_threshold=null",
                                   "train.stop_after_evals=null"])
    whole = run(cfg, tmp_path / "whole", progress=False)
    assert whole.summary["gradient_steps"] > 0
    run(cfg, tmp_path / "parts", progress=False, pause_at=2000)
    parts = resume(tmp_path / "parts", progress=False).run_dir

    def weights(d):
        name = json.loads((d / "checkpoints" / "latest.json").read_text())["checkpoint"]
        return load_file(str(d / "checkpoints" / name / "weights.safetensors"))

    wa, wb = weights(whole.run_dir), weights(parts)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_n_step_folding_works_with_prioritized_replay(tmp_path):
    from dqnlab.replay import PrioritizedReplay
    from dqnlab.training.loop import loop
    from dqnlab.training.parts import assemble

    cfg = load_config("cartpole", ["agent.target=nstep", "agent.n_step=3", "replay.kind=prioritized",
                                   "train.total_steps=2000", "train.stop_threshold=null",
                                   "train.stop_after_evals=null"])
    (tmp_path / "r").mkdir()
    trainer = assemble(cfg, tmp_path / "r", progress=False)
    loop(trainer)
    rb = trainer.replay
    assert isinstance(rb, PrioritizedReplay) and trainer.agent.updates > 0
    d = rb.discount[: len(rb)]
    gamma = cfg.agent.gamma
    powers = np.array([gamma**k for k in (1, 2, 3)], dtype=np.float32)
    assert np.isclose(d[:, None], powers[None, :]).any(axis=1).all()  # every discount is gamma^1..3
    assert np.isclose(d, powers[2]).any()
    assert rb.tree.total > 0 and rb.max_priority != 1.0  # priorities came from the learner
