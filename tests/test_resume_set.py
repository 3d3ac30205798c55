"""resume --set: a finished run trains longer; the fields a checkpoint is shaped by cannot change."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import dqnlab
from dqnlab.config import ConfigError, load_config
from dqnlab.training.evaluate import read_run_config
from dqnlab.training.log import read_csv
from dqnlab.training.run import run

SRC = str(Path(__file__).resolve().parents[1] / "src")


@pytest.fixture
def finished(tmp_path, tiny_overrides):
    return run(load_config("cartpole", tiny_overrides), tmp_path / "r", progress=False)


def test_a_finished_run_trains_longer(finished):
    d = finished.run_dir
    assert finished.summary["status"] == "finished" and finished.summary["env_steps"] < 2000
    episodes = finished.summary["episodes"]
    again = dqnlab.resume(d, progress=False)
    assert again.note and "already finished" in again.note
    longer = dqnlab.resume(d, ["train.total_steps=2500"], progress=False)
    s = longer.summary
    assert s["status"] == "finished" and s["env_steps"] >= 2500 and s["resumes"] == 1
    assert s["stop_reason"] == "reached train.total_steps = 2500"
    assert read_run_config(d).train.total_steps == 2500  # the new config is the run's
    rows = read_csv(d / "metrics.csv")
    assert len(rows) == s["episodes"] > episodes
    assert [int(r["episode"]) for r in rows] == list(range(1, len(rows) + 1))


def test_a_resumed_run_says_running_until_it_ends(finished, monkeypatch):
    """A finished run trained longer: its summary.json says running from the resume on (a tool reading it meanwhile
    must not take the old summary for the run's end), then finished."""
    from dqnlab.training import loop

    seen, real = [], loop.evaluate

    def spy(run, records):
        seen.append(json.loads((finished.run_dir / "summary.json").read_text())["status"])
        return real(run, records)

    monkeypatch.setattr(loop, "evaluate", spy)
    longer = dqnlab.resume(finished.run_dir, ["train.total_steps=2500"], progress=False)
    assert seen and set(seen) == {"running"}
    assert longer.summary["status"] == "finished"
    assert json.loads((finished.run_dir / "summary.json").read_text())["status"] == "finished"


@pytest.mark.parametrize("override, field", [("net.hidden=[16]", "net"), ("replay.capacity=100", "replay.capacity"),
                                             ("env.num_envs=2", "env"), ("agent.target=nstep", "agent.target"),
                                             ("seed=5", "seed")])
def test_shape_changes_are_refused_naming_the_field(finished, override, field):
    before = (finished.run_dir / "config.yaml").read_text()
    with pytest.raises(ConfigError, match=f"{field} cannot change on resume"):
        dqnlab.resume(finished.run_dir, [override], progress=False)
    assert (finished.run_dir / "config.yaml").read_text() == before


def test_a_bad_value_is_validated_as_trains_set_is(finished):
    with pytest.raises(ConfigError, match="total_steps"):
        dqnlab.resume(finished.run_dir, ["train.total_steps=-5"], progress=False)
    with pytest.raises(ConfigError, match="no_such_field"):
        dqnlab.resume(finished.run_dir, ["train.no_such_field=1"], progress=False)


def test_cli_resume_set(finished):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    cmd = [sys.executable, "-m", "dqnlab", "resume", str(finished.run_dir), "-q"]
    bad = subprocess.run([*cmd, "--set", "net.hidden=[8]"], capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2 and "net cannot change on resume" in bad.stderr + bad.stdout
    ok = subprocess.run([*cmd, "--set", "train.total_steps=1800"], capture_output=True, text=True, env=env,
                        timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert read_run_config(finished.run_dir).train.total_steps == 1800
