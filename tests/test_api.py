"""The Python API: the README's example in a loop over seeds, typed signatures, a policy on one observation."""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import dqnlab

SRC = str(Path(__file__).resolve().parents[1] / "src")
TINY = ["train.total_steps=600", "train.learning_starts=100", "train.eval_every=300", "train.eval_episodes=2",
        "train.stop_threshold=null", "train.stop_after_evals=null", "replay.capacity=1000", "explore.steps=400"]


def test_the_readme_example_runs_in_a_loop_over_seeds(tmp_path):
    """Each call of the README's example, twice, in a fresh interpreter: the names stay the functions."""
    code = f"""
import json, sys
import dqnlab
out = []
for seed in (0, 1):
    run_dir = {str(tmp_path)!r} + f"/cp{{seed}}"
    result = dqnlab.train(dqnlab.load_config("cartpole", ["agent.lr=1e-3", *{TINY!r}], seed=seed), run_dir,
                          progress=False)
    policy = dqnlab.load(run_dir)
    ev = dqnlab.evaluate(run_dir, episodes=2)
    again = dqnlab.resume(run_dir, progress=False)
    out.append([result.summary["seed"], result.summary["final_eval_mean"], ev.mean, again.note is not None,
                int(policy([0.0, 0.0, 0.0, 0.0]))])
print(json.dumps(out))
"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert [row[0] for row in out] == [0, 1]
    for _, final, mean, finished_note, action in out:
        assert final is not None and mean > 0 and finished_note and action in (0, 1)


def test_public_functions_are_typed_without_catch_all_keywords():
    for name in ("train", "train_population", "resume", "evaluate", "load", "load_config"):
        fn = getattr(dqnlab, name)
        sig = inspect.signature(fn)
        assert fn.__doc__ and len(fn.__doc__) > 40, name
        assert sig.return_annotation not in (inspect.Signature.empty, "Any"), name
        assert not any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()), name
        for p in sig.parameters.values():
            assert p.annotation is not inspect.Parameter.empty, f"{name}({p.name})"
    assert inspect.signature(dqnlab.make_env).return_annotation == "gymnasium.Env"


def test_a_policy_takes_one_observation_or_a_batch(tmp_path):
    d = dqnlab.train(dqnlab.load_config("cartpole", TINY), tmp_path / "r", progress=False).run_dir
    policy = dqnlab.load(d)
    batch = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    q = policy.q_values(batch)
    assert q.shape == (5, 2) and policy(batch).shape == (5,)
    for i in range(5):
        one = policy(batch[i])
        assert isinstance(one, int) and one == int(policy.q_values(batch[i]).argmax())
        np.testing.assert_allclose(policy.q_values(batch[i]), q[i], rtol=1e-5)  # a batch of one: same numbers
    assert policy.q_values(batch[0]).shape == (2,)
