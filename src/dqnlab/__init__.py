"""dqnlab: a deep Q-learning lab.

Importing dqnlab registers its environments with Gymnasium (``dqnlab/QWOP-v0`` and the others of
``dqnlab.envs``), so ``gymnasium.make("dqnlab/QWOP-v0")`` works after ``import dqnlab``; the registrations name
their entry points as strings, so neither torch nor Box2D is imported until an environment is made or a run starts.

Public API (imports stay light; torch loads on first use):
    train(config, out_dir)     -> RunResult   run a config to its end (dqnlab.training.run.run)
    resume(run_dir)            -> RunResult   continue a run from its newest checkpoint, optionally for longer
    evaluate(run_dir, ...)     -> EvalResult  greedy episodes of a trained run
    load(run_dir)              -> Policy      the trained policy, callable on one observation or a batch
    load_config(preset_or_yaml, overrides)   -> RunConfig  a validated config
    make_env(env_config)       -> gymnasium.Env           one environment
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from dqnlab._version import __version__

if TYPE_CHECKING:
    import gymnasium

    from dqnlab.config import EnvConfig, RunConfig
    from dqnlab.training.evaluate import EvalResult, Policy
    from dqnlab.training.run import RunResult

__all__ = ["__version__", "train", "resume", "evaluate", "load", "load_config", "make_env"]


def train(config: RunConfig | str | Path, out_dir: str | Path | None = None, *, progress: bool = True,
          overwrite: bool = False, pause_at: int | None = None) -> RunResult:
    """Train ``config`` (a RunConfig, a preset name or a YAML path) into the run folder ``out_dir`` (default
    ``runs/<config.name>``) and return its RunResult (``.run_dir``, ``.summary``: summary.json's contents).

    progress: print the live progress line on stderr. overwrite: replace an existing run folder (else it is an
    error). pause_at: stop after that many env steps with a checkpoint, for ``resume`` to continue."""
    from dqnlab.training.run import run

    return run(config, out_dir, progress=progress, overwrite=overwrite, pause_at=pause_at)


def resume(run_dir: str | Path, overrides: list[str] | None = None, *, progress: bool = True,
           pause_at: int | None = None) -> RunResult:
    """Continue the run in ``run_dir`` from its newest readable checkpoint to its configured end.

    overrides: ``"section.field=value"`` changes to the run's config before it goes on, as ``dqnlab resume
    --set`` takes them (e.g. ``["train.total_steps=200000"]`` trains a finished run longer); only fields that
    leave the shapes of the checkpoint alone may change."""
    from dqnlab.training.run import resume as _resume

    return _resume(run_dir, overrides=overrides, progress=progress, pause_at=pause_at)


def evaluate(run_dir: str | Path, episodes: int = 10, seed: int | None = None, best: bool = False,
             epsilon: float | None = None) -> EvalResult:
    """``episodes`` evaluation episodes of a trained run (``.mean``, ``.returns``, ``.scores``...).

    seed: the first episode's seed (default: seeds apart from training's). best: the best-evaluated weights
    instead of the newest checkpoint's. epsilon: the exploration rate while evaluating (default the config's
    ``explore.eval_epsilon``; 0 for greedy)."""
    from dqnlab.training.evaluate import evaluate_run

    return evaluate_run(run_dir, episodes=episodes, seed=seed, best=best, epsilon=epsilon)


def load(run_dir: str | Path, best: bool = False) -> Policy:
    """The trained policy of ``run_dir`` (its newest checkpoint, or with ``best`` its best-evaluated weights):
    ``policy(obs)`` gives the greedy action of one observation (an int) or of a batch (an int array), and
    ``policy.q_values(obs)`` the Q-values, (A,) or (B, A)."""
    from dqnlab.training.evaluate import load_policy

    return load_policy(run_dir, best=best)


def load_config(source: str | Path, overrides: list[str] | None = None, seed: int | None = None) -> RunConfig:
    """A validated RunConfig from a preset name or a YAML file, with ``"section.field=value"`` overrides (as
    ``--set`` takes them) and an optional seed. Raises ConfigError naming the field, the value and what is
    allowed."""
    from dqnlab.config import load_config as _load

    return _load(source, overrides, seed)


def make_env(env_config: EnvConfig, render_mode: str | None = None, **env_kwargs: Any) -> gymnasium.Env:
    """One environment as ``env_config`` (a RunConfig's ``.env``) describes it, wrappers included;
    ``env_kwargs`` go to its constructor on top of ``env_config.kwargs``."""
    from dqnlab.envs import make_env as _make

    return _make(env_config, render_mode=render_mode, **env_kwargs)


import dqnlab.envs  # noqa: E402, F401 - registers dqnlab's environments (gymnasium, no torch, no Box2D)
