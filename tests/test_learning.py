"""Learning tests: the shipped presets learn what they promise, at a fixed seed."""

import pytest

from dqnlab.config import load_config
from dqnlab.train.evaluate import evaluate_run
from dqnlab.train.loop import run


@pytest.mark.slow
def test_cartpole_preset_reaches_475(tmp_path):
    result = run(load_config("cartpole", seed=0), tmp_path / "cartpole", progress=False)
    s = result.summary
    assert s["final_eval_mean"] >= 475, s
    assert s["solved_at_step"] is not None and s["solved_at_step"] <= 50_000
    # the policy the run ends with holds on episodes it has never seen
    fresh = evaluate_run(result.run_dir, episodes=20, seed=2024)
    assert fresh.mean >= 475, fresh.returns
