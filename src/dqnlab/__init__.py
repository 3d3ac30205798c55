"""dqnlab: a deep Q-learning lab.

Importing dqnlab registers its environments with Gymnasium (``dqnlab/QWOP-v0`` and the others of
``dqnlab.envs``), so ``gymnasium.make("dqnlab/QWOP-v0")`` works after ``import dqnlab``; the registrations name
their entry points as strings, so neither torch nor Box2D is imported until an environment is made or a run starts.

Public API (imports stay light; torch loads on first use):
    train(config, out_dir)     -> RunResult   run a config to its end (dqnlab.training.run.run)
    train_population(config, seeds, out_dir) -> PopulationResult   the seeds (or ``configs=``) trained together in
                                              one process, a run folder per member and population.json
    resume(run_dir)            -> RunResult   continue a run from its newest checkpoint, optionally for longer; on a
                                              population folder, the population (-> PopulationResult)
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
    from collections.abc import Sequence

    import gymnasium

    from dqnlab.config import EnvConfig, RunConfig
    from dqnlab.population.run import PopulationResult
    from dqnlab.training.evaluate import EvalResult, Policy
    from dqnlab.training.run import RunResult

__all__ = ["__version__", "train", "train_population", "resume", "evaluate", "load", "load_config", "make_env"]


def train(config: RunConfig | str | Path, out_dir: str | Path | None = None, *, progress: bool = True,
          overwrite: bool = False, pause_at: int | None = None) -> RunResult:
    """Train ``config`` (a RunConfig, a preset name or a YAML path) into the run folder ``out_dir`` (default
    ``runs/<config.name>``) and return its RunResult (``.run_dir``, ``.summary``: summary.json's contents).

    progress: print the live progress line on stderr. overwrite: replace an existing run folder (else it is an
    error). pause_at: stop after that many env steps with a checkpoint, for ``resume`` to continue."""
    from dqnlab.training.run import run

    return run(config, out_dir, progress=progress, overwrite=overwrite, pause_at=pause_at)


def train_population(config: RunConfig | str | Path | None = None, seeds: Sequence[int] | str | None = None,
                     out_dir: str | Path | None = None, *, configs: Sequence[RunConfig | str | Path] | None = None,
                     progress: bool = True, overwrite: bool = False, pause_at: int | None = None
                     ) -> PopulationResult:
    """Train a population: ``config`` (a RunConfig, a preset name or a YAML path) once per seed of ``seeds`` (a
    list of ints, or a string such as ``"0-9"`` or ``"0,3,7"``), or the explicit ``configs`` (members that share
    their shapes and may differ in any other setting), together in one process. Each member writes an ordinary
    run folder under ``out_dir`` (``seed_<s>``; default ``out_dir`` as ``train``'s: ``runs/<name>``), beside
    ``population.json``. Returns the PopulationResult (``.run_dir``, ``.members``: a dict each with dir, seed,
    status and summary; ``.pooled``: the IQM of the final evaluations with its interval, how many reached the
    threshold and the env steps to it).

    progress: the live progress line on stderr. overwrite: replace an existing population folder. pause_at: stop
    once the members' shared clock reaches that many env steps, checkpointed, for ``resume`` to continue."""
    from dqnlab.config import ConfigError, RunConfig, default_run_dir
    from dqnlab.config import load_config as _load
    from dqnlab.population.members import with_seeds
    from dqnlab.population.run import train_population as _train_population

    if (config is None) == (configs is None):
        raise ConfigError("train_population: give config (with seeds) or configs, one of the two"
                          + ("" if config is None else f"; got both config = {config!r} and configs"))
    if configs is not None:
        if seeds is not None:
            raise ConfigError(f"train_population: seeds = {seeds!r} with configs: each config carries its own seed; "
                              "give seeds with config, or set the seeds in the configs")
        if isinstance(configs, str | Path) or not configs:
            raise ConfigError(f"train_population: configs = {configs!r}: allowed is a non-empty list of RunConfigs, "
                              "preset names or YAML paths")
        sources = list(configs)
        cfgs = [c if isinstance(c, RunConfig) else _load(c) for c in sources]
        source: RunConfig | str | Path = sources[0]
    else:
        source = config
        cfg = config if isinstance(config, RunConfig) else _load(config)
        cfgs = with_seeds(cfg, _seed_list(seeds))
    folder = Path(out_dir) if out_dir is not None else default_run_dir(source, cfgs[0])
    return _train_population(cfgs, folder, progress=progress, overwrite=overwrite, pause_at=pause_at)


def _seed_list(seeds: Sequence[int] | str | None) -> list[int]:
    """``seeds`` as a list of distinct non-negative ints; ConfigError naming the value otherwise."""
    from dqnlab.config import ConfigError
    from dqnlab.population.members import parse_seeds

    if seeds is None:
        raise ConfigError("train_population: seeds = None: give the members' seeds (a list of ints, or a string "
                          "such as '0-9'), or configs")
    if isinstance(seeds, str):
        return parse_seeds(seeds)
    out = list(seeds)
    bad = [s for s in out if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if not out or bad:
        raise ConfigError(f"train_population: seeds = {seeds!r}: allowed is a non-empty list of non-negative "
                          "integers" + (f" ({bad[0]!r} is not one)" if bad else ""))
    twice = sorted({s for s in out if out.count(s) > 1})
    if twice:
        raise ConfigError(f"train_population: seeds = {seeds!r}: seed {twice[0]} is named twice")
    return out


def resume(run_dir: str | Path, overrides: list[str] | None = None, *, progress: bool = True,
           pause_at: int | None = None) -> RunResult | PopulationResult:
    """Continue the run in ``run_dir`` from its newest readable checkpoint to its configured end; on a population
    folder (``population.json``), its members still training, together and exactly (a PopulationResult).

    overrides: ``"section.field=value"`` changes to the run's config before it goes on, as ``dqnlab resume
    --set`` takes them (e.g. ``["train.total_steps=200000"]`` trains a finished run longer); only fields that
    leave the shapes of the checkpoint alone may change. A population takes none: give them to a member's folder,
    which then continues alone."""
    from dqnlab.population.folder import example_member, is_population

    if is_population(run_dir):
        from dqnlab.config import ConfigError
        from dqnlab.population.run import resume_population

        if overrides:
            raise ConfigError(f"resume: overrides = {overrides!r} on the population {run_dir}: a population resumes "
                              "as it was configured; give overrides to one member's folder (it then continues "
                              f"alone), e.g. resume({example_member(run_dir)!r}, {overrides!r})")
        return resume_population(run_dir, progress=progress, pause_at=pause_at)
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
