"""Shared by the tests that pause a run and resume it: the uninterrupted run and the paused-then-resumed one, and
the checks that they end alike (the last checkpoint's weights and states, the records without wall times)."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors.torch import load_file

from dqnlab.training.log import read_csv
from dqnlab.training.run import resume, run


def last_checkpoint(run_dir: Path) -> Path:
    latest = json.loads((run_dir / "checkpoints" / "latest.json").read_text())["checkpoint"]
    return run_dir / "checkpoints" / latest


def whole_and_resumed(cfg, tmp_path: Path, pause_at: int) -> tuple[Path, Path]:
    """The run of ``cfg`` uninterrupted, and the same run paused at env step ``pause_at`` and resumed to its end:
    their folders. The paused part must have stopped as interrupted, within one vector step of ``pause_at``."""
    whole = run(cfg, tmp_path / "whole", progress=False).run_dir
    first = run(cfg, tmp_path / "parts", progress=False, pause_at=pause_at)
    assert first.summary["status"] == "interrupted"
    assert pause_at <= first.summary["env_steps"] < pause_at + cfg.env.num_envs
    second = resume(tmp_path / "parts", progress=False)
    assert second.summary["status"] == "finished"
    return whole, second.run_dir


def assert_same_tensors(a_dir: Path, b_dir: Path, name: str = "weights.safetensors") -> dict:
    """The last checkpoints' ``name`` files hold the same tensors, bit for bit; returns the first's."""
    a, b = (load_file(str(last_checkpoint(d) / name)) for d in (a_dir, b_dir))
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), f"{name}: {k} differs after the resume"
    return a


def assert_same_records(a_dir: Path, b_dir: Path, files: tuple[str, ...] = ("metrics.csv", "evals.csv")) -> None:
    """The runs' records agree row for row, wall times aside."""
    def rows(d: Path, name: str) -> list[dict]:
        return [{k: v for k, v in r.items() if "wall" not in k} for r in read_csv(d / name)]

    for name in files:
        assert rows(a_dir, name) == rows(b_dir, name), f"{name} differs after the resume"
