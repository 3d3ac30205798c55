"""Populations: members trained together in one process, each into an ordinary run folder.

These tests run the population loop on the reference agent (``population_reference.LoopedAgents``: the members'
own DQNAgents called one after another), which isolates the loop's bookkeeping: folders, the shared clock,
checkpoints and exact resume, members that drop out. ``test_population_stacked.py`` tests the stacked maths."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from dqnlab.config import ConfigError, load_config
from dqnlab.errors import RunFolderError
from dqnlab.population import run as prun
from dqnlab.population.members import check_members, fuse_key, parse_seeds, with_seeds
from dqnlab.training.evaluate import evaluate_run
from dqnlab_test_envs import FLAKY
from population_reference import LoopedAgents

SMALL = ["train.total_steps=1600", "train.eval_every=400", "train.eval_episodes=2", "train.learning_starts=200",
         "env.num_envs=4", "train.checkpoint_every_episodes=5"]


@pytest.fixture
def looped(monkeypatch):
    monkeypatch.setattr(prun, "AGENT", [LoopedAgents])


def rows(path, drop=("wall_s", "train_wall_s")):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_parse_seeds():
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("5") == [5]
    assert parse_seeds("0-2,7, 9") == [0, 1, 2, 7, 9]
    for bad, says in (("3-1", "backwards"), ("a", "allowed"), ("1,1", "twice"), ("-2", "allowed")):
        with pytest.raises(ConfigError, match=says):
            parse_seeds(bad)


def test_members_must_share_shapes():
    a = load_config("cartpole")
    b = load_config("cartpole", ["net.hidden=[32, 32]"])
    c = load_config("cartpole", ["agent.lr=0.01", "agent.gamma=0.9", "explore.steps=100", "seed=4"])
    assert fuse_key(a) == fuse_key(c) != fuse_key(b)
    check_members([a, c])
    with pytest.raises(ConfigError, match=r"net = .*train it apart"):
        check_members([a, b])


def test_members_write_run_folders(looped, tmp_path):
    cfg = load_config("cartpole", SMALL)
    result = prun.train_population(with_seeds(cfg, [0, 1, 2]), tmp_path / "pop", progress=False)
    manifest = json.loads((tmp_path / "pop" / "population.json").read_text())
    assert [m["dir"] for m in manifest["members"]] == ["seed_0", "seed_1", "seed_2"]
    assert all(m["status"] == "finished" for m in manifest["members"])
    assert manifest["pooled"]["members"] == 3 and manifest["pooled"]["final_eval_mean"]["n"] == 3
    assert len(result.members) == 3
    for k in range(3):
        folder = tmp_path / "pop" / f"seed_{k}"
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["status"] == "finished" and summary["env_steps"] >= 1600
        assert len(rows(folder / "evals.csv")) >= 4
        assert evaluate_run(folder, episodes=2).mean > 0  # an ordinary run folder: eval works on it
    # the members learned apart: different seeds, different episodes
    returns = [[r["return"] for r in rows(tmp_path / "pop" / f"seed_{k}" / "metrics.csv")] for k in range(3)]
    assert returns[0] != returns[1] != returns[2]


def test_a_member_does_not_depend_on_the_others(looped, tmp_path):
    cfg = load_config("cartpole", SMALL)
    prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "a", progress=False)
    other = cfg.model_copy(update={"agent": cfg.agent.model_copy(update={"lr": 0.01})})
    prun.train_population([*with_seeds(other, [5]), *with_seeds(cfg, [1])], tmp_path / "b", progress=False,
                          dirs=["other", "seed_1"])
    for name in ("metrics.csv", "evals.csv"):
        assert rows(tmp_path / "a" / "seed_1" / name) == rows(tmp_path / "b" / "seed_1" / name)


def test_paused_population_resumes_exactly(looped, tmp_path):
    cfg = load_config("cartpole", SMALL)
    cfgs = [*with_seeds(cfg, [0]), cfg.model_copy(update={"seed": 1, "agent": cfg.agent.model_copy(
        update={"lr": 0.004, "double": False})})]
    prun.train_population(cfgs, tmp_path / "whole", progress=False)
    prun.train_population(cfgs, tmp_path / "parts", progress=False, pause_at=700)
    manifest = json.loads((tmp_path / "parts" / "population.json").read_text())
    assert {m["status"] for m in manifest["members"]} == {"interrupted"}
    prun.resume_population(tmp_path / "parts", progress=False)
    for folder in ("seed_0", "seed_1"):
        for name in ("metrics.csv", "evals.csv"):
            assert rows(tmp_path / "whole" / folder / name) == rows(tmp_path / "parts" / folder / name), name
        whole = json.loads((tmp_path / "whole" / folder / "summary.json").read_text())
        parts = json.loads((tmp_path / "parts" / folder / "summary.json").read_text())
        assert parts["resumes"] == 1
        for key in ("env_steps", "episodes", "gradient_steps", "final_eval_mean", "best_eval_mean"):
            assert whole[key] == parts[key], key
    again = prun.resume_population(tmp_path / "parts", progress=False)
    assert "nothing to resume" in again.note


def test_a_member_whose_environment_fails_drops_out(looped, tmp_path):
    marker = tmp_path / "failed-once"
    cfg = load_config("cartpole", [*SMALL, f"env.id={FLAKY}", "env.kwargs={at_step: 150, once_file: "
                                   f"'{marker}'}}", "env.vectorization=sync"])
    result = prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "pop", progress=False)
    statuses = {m["dir"].rsplit("/", 1)[-1]: m["status"] for m in result.members}
    assert statuses == {"seed_0": "environment error", "seed_1": "finished"}
    assert "FlakyCartPole fails" in result.members[0]["error"]
    assert json.loads((tmp_path / "pop" / "seed_0" / "summary.json").read_text())["status"] == "environment error"
    assert np.isfinite(result.pooled["final_eval_mean"]["mean"])


def _assert_stacked_matches_looped(tmp_path) -> None:
    """Each member's evaluations (float rounding aside) and episodes in tmp_path/stacked equal tmp_path/looped's."""
    for folder in ("seed_0", "seed_1"):
        stacked = rows(tmp_path / "stacked" / folder / "evals.csv")
        looped = rows(tmp_path / "looped" / folder / "evals.csv")
        assert [r["step"] for r in stacked] == [r["step"] for r in looped]
        assert np.allclose([float(r["mean"]) for r in stacked], [float(r["mean"]) for r in looped], atol=1e-6)
        assert rows(tmp_path / "stacked" / folder / "metrics.csv", drop=("wall_s", "loss")) == \
            rows(tmp_path / "looped" / folder / "metrics.csv", drop=("wall_s", "loss"))


def test_stacked_agent_trains_as_the_members_own_agents(monkeypatch, tmp_path):
    """The stacked networks (one batched computation) against the members' own DQNAgents in turn: the same
    episodes, evaluations and checkpoints, member by member (float rounding aside)."""
    cfg = load_config("cartpole", SMALL)
    cfgs = [*with_seeds(cfg, [0]), cfg.model_copy(update={"seed": 1, "agent": cfg.agent.model_copy(
        update={"lr": 0.004, "double": False, "loss": "huber"})})]
    prun.train_population(cfgs, tmp_path / "stacked", progress=False, pause_at=600)
    prun.resume_population(tmp_path / "stacked", progress=False)  # the stacked path resumes too
    monkeypatch.setattr(prun, "AGENT", [LoopedAgents])
    prun.train_population(cfgs, tmp_path / "looped", progress=False)
    _assert_stacked_matches_looped(tmp_path)


def test_study2s_code_protocol_stacks_as_its_members_own_agents(monkeypatch, tmp_path):
    """Study 002's code's options in a population: per-layer activations (a linear first layer), the target
    copied at each member's episode ends (two copies, so some vector steps end an episode of one copy only),
    epsilon per env step, the time limit terminal, the -100 and the stop on a mean: the stacked learner trains as
    the members' own DQNAgents do."""
    from dqnlab.population.members import unstacked

    cfg = load_config("study2code-cartpole", ["env.num_envs=2", "train.total_steps=900", "train.learning_starts=100",
                                              "train.eval_every=300", "train.eval_episodes=2",
                                              "train.checkpoint_every_episodes=5", "train.stop_threshold=30"])
    assert unstacked(cfg) is None
    cfgs = [*with_seeds(cfg, [0]), cfg.model_copy(update={"seed": 1, "agent": cfg.agent.model_copy(
        update={"target_update": "hard", "target_update_interval": 50})})]
    prun.train_population(cfgs, tmp_path / "stacked", progress=False)
    monkeypatch.setattr(prun, "AGENT", [LoopedAgents])
    prun.train_population(cfgs, tmp_path / "looped", progress=False)
    _assert_stacked_matches_looped(tmp_path)
    for folder in ("seed_0", "seed_1"):
        summary = json.loads((tmp_path / "stacked" / folder / "summary.json").read_text())
        assert summary["episodes"] > 10


@pytest.mark.parametrize("extra", [["replay.kind=prioritized"], ["agent.target=mc", "train.record_values=true"]])
def test_members_sampled_one_by_one_or_with_values(monkeypatch, tmp_path, extra):
    """Prioritized replay (sampled member by member, priorities put back per member) and Monte-Carlo targets with
    values.csv: the stacked population writes what the members' own agents write."""
    cfg = load_config("cartpole", [*SMALL, "train.total_steps=800", *extra])
    prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "stacked", progress=False)
    monkeypatch.setattr(prun, "AGENT", [LoopedAgents])
    prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "looped", progress=False)
    for folder in ("seed_0", "seed_1"):
        names = ["metrics.csv", "evals.csv"] + (["values.csv"] if "train.record_values=true" in extra else [])
        for name in names:
            a = rows(tmp_path / "stacked" / folder / name, drop=("wall_s", "train_wall_s", "loss", "q_taken"))
            b = rows(tmp_path / "looped" / folder / name, drop=("wall_s", "train_wall_s", "loss", "q_taken"))
            assert a == b, name


def test_a_run_folder_is_not_made_a_population(looped, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.yaml").write_text("seed: 0\n")
    with pytest.raises(RunFolderError, match="is a run or grid folder"):
        prun.train_population(with_seeds(load_config("cartpole", SMALL), [0, 1]), tmp_path / "run", progress=False)
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["config.yaml"]


@pytest.mark.slow
def test_a_killed_population_resumes_exactly(tmp_path):
    """kill -9 of `dqnlab train --seeds` once population.json names a checkpoint past the start; `dqnlab resume`
    then writes what an uninterrupted population writes."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)}
    sets = [a for s in [*SMALL, "train.total_steps=2400"] for a in ("--set", s)]
    cli = [sys.executable, "-m", "dqnlab"]
    subprocess.run([*cli, "train", "cartpole", "--seeds", "0-1", "--out", str(tmp_path / "whole"), "-q", *sets],
                   check=True, env=env, capture_output=True)
    proc = subprocess.Popen([*cli, "train", "cartpole", "--seeds", "0-1", "--out", str(tmp_path / "killed"), "-q",
                             *sets], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = tmp_path / "killed" / "population.json"
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            try:
                if json.loads(manifest.read_text())["clock"]["steps"] > 0:
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.02)
        assert proc.poll() is None, "the population ended before a checkpoint past its start could be seen"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    done = subprocess.run([*cli, "resume", str(tmp_path / "killed"), "-q"], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for folder in ("seed_0", "seed_1"):
        for name in ("metrics.csv", "evals.csv"):
            assert rows(tmp_path / "whole" / folder / name) == rows(tmp_path / "killed" / folder / name), name


def test_a_population_resumed_without_its_replays_refills_before_learning(looped, tmp_path):
    """train.save_replay = false: as a single run, the members refill train.learning_starts env steps of replay
    after the resume before they take a gradient step again."""
    cfg = load_config("cartpole", [*SMALL, "train.save_replay=false"])
    prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "p", progress=False, pause_at=700)
    before = [json.loads((tmp_path / "p" / f / "summary.json").read_text())["gradient_steps"]
              for f in ("seed_0", "seed_1")]
    steps = json.loads((tmp_path / "p" / "population.json").read_text())["clock"]["steps"]
    prun.resume_population(tmp_path / "p", progress=False, pause_at=steps + 150)  # learning_starts is 200
    after = [json.loads((tmp_path / "p" / f / "summary.json").read_text())["gradient_steps"]
             for f in ("seed_0", "seed_1")]
    assert before == after and min(before) > 0
    prun.resume_population(tmp_path / "p", progress=False)
    done = [json.loads((tmp_path / "p" / f / "summary.json").read_text()) for f in ("seed_0", "seed_1")]
    assert all(s["status"] == "finished" and s["gradient_steps"] > b for s, b in zip(done, before, strict=True))
