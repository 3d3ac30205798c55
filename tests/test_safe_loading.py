"""Nothing a user hands dqnlab can run code: pickle payloads in place of every run file are refused in words."""

import json
import pickle

import numpy as np
import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import load_config
from dqnlab.training import checkpoint as ckpt
from dqnlab.training.run import run

runner = CliRunner()


class Payload:
    """Unpickling this creates a marker file: proof that code ran."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("safe") / "r"
    run(load_config("cartpole", ["train.total_steps=1200", "train.stop_threshold=null",
                                 "train.stop_after_evals=null"]), d, progress=False)
    return d


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def _newest(d):
    return d / "checkpoints" / json.loads((d / "checkpoints" / "latest.json").read_text())["checkpoint"]


@pytest.mark.parametrize("victim", ["weights.safetensors", "state.safetensors", "state.json", "replay.npz",
                                    "loop.npz"])
def test_pickle_payload_in_a_checkpoint_never_runs(trained, tmp_path, victim):
    d = _copy(trained, tmp_path / "r")
    summary = json.loads((d / "summary.json").read_text())
    (d / "summary.json").write_text(json.dumps({**summary, "status": "running"}))  # as if killed: resume loads
    marker = tmp_path / "pwned"
    for folder in (d / "checkpoints").glob("step_*"):  # every checkpoint, so no fallback hides it
        (folder / victim).write_bytes(pickle.dumps(Payload(marker)))
    for command in (["resume", str(d), "-q"], ["eval", str(d)]):
        result = runner.invoke(app, command)
        if victim in ("weights.safetensors",) or command[0] == "resume":
            assert result.exit_code == 2, (command, result.output)
            assert "damaged" in result.output or "missing" in result.output
        assert "Traceback" not in result.output
    assert not marker.exists(), "a pickle payload ran"


def test_npz_with_object_arrays_is_refused(trained, tmp_path):
    d = _copy(trained, tmp_path / "r")
    newest = _newest(d)
    with open(newest / "replay.npz", "wb") as fh:
        np.savez(fh, obs=np.array([Payload(tmp_path / "pwned")], dtype=object))
    with pytest.raises(ckpt.CheckpointError, match="replay.npz"):
        ckpt.Checkpoint(newest).arrays("replay")
    assert not (tmp_path / "pwned").exists()


def test_yaml_with_python_tags_is_refused(trained, tmp_path):
    d = _copy(trained, tmp_path / "r")
    marker = tmp_path / "pwned"
    (d / "config.yaml").write_text(f"!!python/object/apply:os.system ['touch {marker}']\n")
    result = runner.invoke(app, ["eval", str(d)])
    assert result.exit_code == 2 and "not valid YAML" in result.output
    assert not marker.exists()


def test_newer_checkpoint_format_gets_a_clear_message(trained, tmp_path):
    d = _copy(trained, tmp_path / "r")
    for folder in (d / "checkpoints").glob("step_*"):
        meta = json.loads((folder / "state.json").read_text())
        meta["format_version"] = ckpt.FORMAT_VERSION + 1
        meta["dqnlab_version"] = "9.0.0"
        (folder / "state.json").write_text(json.dumps(meta))
    result = runner.invoke(app, ["eval", str(d)])
    assert result.exit_code == 2
    assert f"format {ckpt.FORMAT_VERSION + 1}" in result.output and "9.0.0" in result.output


def test_weights_that_do_not_fit_name_the_tensor_and_shapes(trained, tmp_path):
    d = _copy(trained, tmp_path / "r")
    text = (d / "config.yaml").read_text().replace("  - 64\n  - 64\n", "  - 64\n  - 32\n")
    (d / "config.yaml").write_text(text)
    result = runner.invoke(app, ["eval", str(d)])
    assert result.exit_code == 2
    assert "online.hidden.1.weight" in result.output and "(64, 64)" in result.output
    assert "(32, 64)" in result.output


@pytest.mark.parametrize("victim", ["weights.safetensors", "state.safetensors", "state.json", "replay.npz",
                                    "loop.npz"])
@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_one_damaged_file_falls_back_to_the_previous_checkpoint(trained, tmp_path, victim, damage):
    d = _copy(trained, tmp_path / "r")
    folders = sorted((d / "checkpoints").glob("step_*"))
    assert len(folders) == 2, "the last two checkpoints are kept"
    file = folders[-1] / victim
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2] if damage == "truncate" else b"\x00garbage" * 10)
    assert ckpt.load_latest(d / "checkpoints").path == folders[0]
    summary = json.loads((d / "summary.json").read_text())
    (d / "summary.json").write_text(json.dumps({**summary, "status": "running"}))
    result = runner.invoke(app, ["resume", str(d), "-q"])
    assert result.exit_code == 0, result.output
