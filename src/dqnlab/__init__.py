"""dqnlab: a deep Q-learning lab.

Importing dqnlab registers its environments with Gymnasium (``dqnlab/QWOP-v0`` and the others of
``dqnlab.envs``), so ``gymnasium.make("dqnlab/QWOP-v0")`` works after ``import dqnlab``; the registrations name
their entry points as strings, so neither torch nor Box2D is imported until an environment is made or a run starts.

Public API (imports stay light; torch loads on first use):
    train(config, out_dir)  -> RunResult     run a config to its end (dqnlab.training.run.run)
    evaluate(run_dir, ...)  -> EvalResult    greedy episodes of a trained run
    load(run_dir)           -> Policy        the trained policy, callable on observations
    load_config(preset_or_yaml, overrides)   a validated RunConfig
    make_env(env_config)                     one Gymnasium environment
"""

from __future__ import annotations

from typing import Any

from dqnlab._version import __version__

__all__ = ["__version__", "train", "evaluate", "load", "load_config", "make_env"]


def train(config: Any, out_dir: Any = None, **kwargs: Any) -> Any:
    from dqnlab.training.run import run

    return run(config, out_dir, **kwargs)


def evaluate(run_dir: Any, **kwargs: Any) -> Any:
    from dqnlab.training.evaluate import evaluate_run

    return evaluate_run(run_dir, **kwargs)


def load(run_dir: Any, **kwargs: Any) -> Any:
    from dqnlab.training.evaluate import load_policy

    return load_policy(run_dir, **kwargs)


def load_config(source: Any, overrides: list[str] | None = None, seed: int | None = None) -> Any:
    from dqnlab.config import load_config as _load

    return _load(source, overrides, seed)


def make_env(env_config: Any, **kwargs: Any) -> Any:
    from dqnlab.envs import make_env as _make

    return _make(env_config, **kwargs)


import dqnlab.envs  # noqa: E402, F401 - registers dqnlab's environments (gymnasium, no torch, no Box2D)
