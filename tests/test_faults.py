"""Faults done for real: an environment that raises, a loss that turns NaN, a disk that fills up."""

import errno
import json

import pytest
import torch
from safetensors.torch import load_file
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.training import checkpoint as ckpt

runner = CliRunner()
FAULTY = ["--set", "env.id=dqnlab-test/FaultyCartPole-v0", "--set", "train.total_steps=3000",
          "--set", "train.checkpoint_every_episodes=10", "--set", "train.stop_threshold=null",
          "--set", "train.stop_after_evals=null", "--set", "train.eval_every=1000", "-q"]


def _train(tmp_path):
    return runner.invoke(app, ["train", "cartpole", "--out", str(tmp_path / "r"), *FAULTY])


def test_environment_error_checkpoints_and_resumes(tmp_path, fault):
    fault.update(armed=True, at=1500, kind="raise")
    result = _train(tmp_path)
    assert result.exit_code == 1, result.output
    assert "raised in step()" in result.output and "simulator crashed" in result.output
    assert "dqnlab resume" in result.output and "Traceback" not in result.output
    latest = json.loads((tmp_path / "r" / "checkpoints" / "latest.json").read_text())
    assert 1000 < latest["step"] < 3000  # the last good state, taken when the error came
    fault.update(armed=False)
    again = runner.invoke(app, ["resume", str(tmp_path / "r"), "-q"])
    assert again.exit_code == 0, again.output
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["status"] == "finished"


def test_nan_loss_stops_without_writing_nan_weights(tmp_path, fault):
    fault.update(armed=True, at=2200, kind="nan")
    result = _train(tmp_path)
    assert result.exit_code == 1, result.output
    assert "diverged" in result.output and "env step" in result.output
    assert "last good checkpoint is" in result.output
    d = tmp_path / "r" / "checkpoints"
    for folder in d.glob("step_*"):
        for name, t in load_file(str(folder / "weights.safetensors")).items():
            assert torch.isfinite(t).all(), f"{folder.name}/{name} holds non-finite weights"
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["status"] == "diverged"
    assert ckpt.load_latest(d).step < 2200 + 8


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES])
def test_failed_write_stops_in_words_and_keeps_the_previous_checkpoint(tmp_path, monkeypatch, code):
    real = ckpt.save_file
    calls = {"n": 0}

    def failing(tensors, filename, *a, **k):
        calls["n"] += 1
        if calls["n"] > 4:  # two checkpoints go through, the third fails
            raise OSError(code, "injected write failure", filename)
        return real(tensors, filename, *a, **k)

    monkeypatch.setattr(ckpt, "save_file", failing)
    result = _train(tmp_path)
    assert result.exit_code == 1, result.output
    assert "could not write" in result.output and "injected write failure" in result.output
    d = tmp_path / "r" / "checkpoints"
    assert not list(d.glob(".tmp-*")), "no half-written checkpoint is left behind"
    good = ckpt.load_latest(d)
    assert good.step > 0 and str(good.path) in result.output
    monkeypatch.setattr(ckpt, "save_file", real)
    again = runner.invoke(app, ["resume", str(tmp_path / "r"), "-q"])
    assert again.exit_code == 0, again.output


def test_environment_error_during_evaluation_is_caught_too(tmp_path, fault):
    # the evaluation copies step too: arm the fault for a step that falls inside the first evaluation
    fault.update(armed=True, at=1000 + 30, kind="raise")
    result = runner.invoke(app, ["train", "cartpole", "--out", str(tmp_path / "r"), *FAULTY[:-1],
                                 "--set", "env.num_envs=1", "-q"])
    assert result.exit_code == 1, (result.output, result.exception)
    assert "evaluation" in result.output and "simulator crashed" in result.output
