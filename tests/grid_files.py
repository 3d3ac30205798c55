"""A tiny grid file for the grid and compare tests: CartPole trials of 1,200 env steps."""

from __future__ import annotations

from pathlib import Path

import yaml

TINY = {"train.total_steps": 1200, "train.eval_every": 600, "train.eval_episodes": 2,
        "train.stop_after_evals": None, "train.stop_threshold": None}


def grid_file(tmp_path: Path, **spec) -> Path:
    """A grid YAML in ``tmp_path`` whose trials start from ``cartpole`` with TINY; ``spec`` adds or replaces keys."""
    data = {"name": "tiny", "base": "cartpole", "set": dict(TINY), **spec}
    path = tmp_path / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
