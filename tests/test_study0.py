"""Study 000's presets: Monte-Carlo targets with reward 0 on the last step, and the recorded values."""

import numpy as np
import pytest

from dqnlab.config import load_config
from dqnlab.replay.nstep import discounted_sums
from dqnlab.training.log import read_csv
from dqnlab.training.run import run


@pytest.mark.parametrize("preset", ["study0-heads", "study0-in-input", "study0-in-output"])
def test_study0_presets_are_000s_settings(preset):
    cfg = load_config(preset)
    assert cfg.net.name == preset and cfg.agent.gamma == 0.9 and cfg.agent.target == "mc"
    assert cfg.agent.lr == 1e-3 and cfg.agent.loss == "mse" and cfg.agent.optimizer == "adam"
    assert cfg.env.terminal_reward == 0.0 and cfg.train.record_values


def test_values_csv_pairs_each_predicted_q_with_the_return_that_followed(tmp_path):
    d = run(load_config("study0-heads", ["train.total_steps=3000"]), tmp_path / "r", progress=False).run_dir
    rows = read_csv(d / "values.csv")
    metrics = {int(r["episode"]): int(r["length"]) for r in read_csv(d / "metrics.csv")}
    by_episode: dict[int, list[dict]] = {}
    for r in rows:
        by_episode.setdefault(int(r["episode"]), []).append(r)
    assert by_episode and set(by_episode) <= set(metrics)
    for ep, ep_rows in by_episode.items():
        assert [int(r["t"]) for r in ep_rows] == list(range(metrics[ep])), "one row per step of the episode"
        # CartPole pays 1 per step; 000 learns 0 on the terminating step (truncated episodes keep their 1)
        n = len(ep_rows)
        last = float(ep_rows[-1]["return"])
        rewards = np.ones(n)
        rewards[-1] = last
        np.testing.assert_allclose([float(r["return"]) for r in ep_rows], discounted_sums(rewards, 0.9),
                                   rtol=1e-5)
        assert last in (0.0, 1.0)
    # the logged returns stay the environment's own: 1 per step
    assert all(float(r["return"]) == int(r["length"]) for r in read_csv(d / "metrics.csv"))
