"""One writer per run folder and per grid folder: a second writer is refused, naming the first; a lock left by a
killed process is taken over; readers go on after a note."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import load_config
from dqnlab.errors import RunFolderError
from dqnlab.experiments import load_grid
from dqnlab.experiments.backends import LocalBackend
from dqnlab.experiments.runner import run_grid
from dqnlab.lock import LOCK_NAME, holder, locked
from dqnlab.training.run import resume, run

SRC = str(Path(__file__).resolve().parents[1] / "src")
runner = CliRunner()

HOLDER = """
import sys, time
from dqnlab.lock import locked
with locked(sys.argv[1]):
    print("holding", flush=True)
    time.sleep(120)
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}


@pytest.fixture
def held(tmp_path):
    """A folder whose lock another process holds (a script named holder.py, argument the folder)."""
    script = tmp_path / "holder.py"
    script.write_text(HOLDER)
    procs = []

    def hold(folder: Path) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, str(script), str(folder)], stdout=subprocess.PIPE, text=True,
                                env=_env())
        procs.append(proc)
        assert proc.stdout.readline().strip() == "holding"
        return proc

    yield hold
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def _tree(folder: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and p.name != LOCK_NAME}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lock") / "r"
    run(load_config("cartpole", ["train.total_steps=600", "train.eval_every=300", "train.eval_episodes=2",
                                 "train.stop_threshold=null", "train.stop_after_evals=null"]), folder, progress=False)
    return folder


def test_the_lock_is_exclusive_says_who_holds_it_and_leaves_no_file(tmp_path):
    d = tmp_path / "r"
    with locked(d) as path:
        info = json.loads(path.read_text())
        assert info["pid"] == os.getpid() and info["command"]
        with pytest.raises(RunFolderError, match=rf"being written by process {os.getpid()} "):
            with locked(d):
                pass
    assert not (d / LOCK_NAME).exists() and holder(d) is None
    with locked(d):  # free again
        pass


def test_a_second_writer_is_refused_naming_the_holder(trained, held):
    proc = held(trained)
    before = _tree(trained)
    info = holder(trained)
    assert info["pid"] == proc.pid and "holder.py" in info["command"]
    for args in (["resume", str(trained), "-q"], ["train", "cartpole", "--out", str(trained), "--overwrite", "-q"],
                 ["train", "cartpole", "--out", str(trained), "-q"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert f"being written by process {proc.pid}" in result.output and "holder.py" in result.output
    with pytest.raises(RunFolderError, match=str(proc.pid)):
        resume(trained, progress=False)
    assert _tree(trained) == before, "--overwrite must not delete a folder another process writes"


def test_readers_note_a_live_folder_and_go_on(trained, held):
    proc = held(trained)
    result = runner.invoke(app, ["eval", str(trained), "--episodes", "2"])
    assert result.exit_code == 0, result.output
    assert f"still being written by process {proc.pid}" in result.output and "mean" in result.output
    result = runner.invoke(app, ["report", str(trained)])
    assert result.exit_code == 0 and f"process {proc.pid}" in result.output


def test_a_killed_holders_lock_is_taken_over(tmp_path, held):
    d = tmp_path / "r"
    proc = held(d)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert json.loads((d / LOCK_NAME).read_text())["pid"] == proc.pid  # the dead process's file is still there
    assert holder(d) is None
    result = run(load_config("cartpole", ["train.total_steps=300", "train.eval_every=0", "train.stop_threshold=null",
                                          "train.stop_after_evals=null"]), d, progress=False)
    assert result.summary["status"] == "finished"
    assert not (d / LOCK_NAME).exists()


def test_a_training_process_holds_its_folder(tmp_path):
    """The real case: `dqnlab train` still running, then resume / train --overwrite into its folder."""
    d = tmp_path / "live"
    proc = subprocess.Popen([sys.executable, "-m", "dqnlab", "train", "cartpole", "--out", str(d), "-q",
                             "--set", "train.total_steps=5000000", "--set", "train.stop_threshold=null",
                             "--set", "train.stop_after_evals=null", "--set", "train.eval_every=0"],
                            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        while (holder(d) or {}).get("pid") != proc.pid or not (d / "checkpoints").is_dir():
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "the training never took its lock"
            time.sleep(0.2)
        for args in (["resume", str(d), "-q"], ["train", "cartpole", "--out", str(d), "--overwrite", "-q"]):
            result = runner.invoke(app, args)
            assert result.exit_code == 2 and f"process {proc.pid}" in result.output, result.output
            assert "dqnlab" in result.output and "train" in result.output
        assert (d / "config.yaml").is_file()
    finally:
        proc.kill()
        proc.wait()
    assert holder(d) is None  # killed: the next writer may go


def test_a_grid_folder_is_locked_too(tmp_path, held):
    grid = tmp_path / "tiny.yaml"
    grid.write_text(yaml.safe_dump({"name": "tiny", "base": "cartpole", "set": {
        "train.total_steps": 300, "train.eval_every": 0, "train.stop_threshold": None,
        "train.stop_after_evals": None}, "axes": {"seed": [0]}}))
    out = tmp_path / "grid"
    proc = held(out)
    with pytest.raises(RunFolderError, match=rf"grid folder is being written by process {proc.pid}"):
        run_grid(load_grid(grid), out, LocalBackend(1), overwrite=True)
    result = runner.invoke(app, ["compare", str(grid), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 2 and f"process {proc.pid}" in result.output
    assert not (out / "grid.yaml").exists(), "--overwrite must not touch a grid folder another process writes"
    listed = runner.invoke(app, ["compare", str(grid), "--out", str(out), "--list"])
    assert listed.exit_code == 0 and f"still being written by process {proc.pid}" in listed.output
    assert "pending" in listed.output
