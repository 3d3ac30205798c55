"""The entry points: ``run`` trains a config into a run folder, ``resume`` continues one from its checkpoint.

``run(config, out_dir)`` is a plain top-level function: everything it does comes from the config, and
everything it learns lands in the run folder:

    config.yaml    the resolved config
    metrics.csv    a row per training episode: episode, step, return, length, epsilon, loss, wall_s, score,
                   train_return, and the columns of the env's metrics families (dqnlab.envs.metrics)
    evals.csv      a row per evaluation: step, mean, std, min, max, episodes, train_wall_s, score_mean, score_std,
                   and the families' evaluation metrics
    values.csv     with train.record_values: study 000's predicted and actual returns (VALUES_COLUMNS)
    summary.json   the run's outcome (see records.py)
    checkpoints/   step_<N>/ (see checkpoint.py), latest.json, best.safetensors + best.json
    tb/            with train.tensorboard: TensorBoard event files
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dqnlab.agent.dqn import resolve_device
from dqnlab.config import ConfigError, RunConfig, apply_overrides, default_run_dir, dump_yaml, load_config, validate
from dqnlab.envs import check_env, snapshot
from dqnlab.errors import RunFolderError, RunStopped
from dqnlab.io import atomic_write_text
from dqnlab.lock import empty_but_lock, holds_files, locked
from dqnlab.nets import build_qnet
from dqnlab.training import checkpoint as ckpt
from dqnlab.training import state
from dqnlab.training.evaluate import read_run_config
from dqnlab.training.loop import OnEval, loop
from dqnlab.training.parts import assemble
from dqnlab.training.records import truncate_to_checkpoint


@dataclass
class RunResult:
    run_dir: Path
    summary: dict[str, Any]
    note: str | None = None  # e.g. why nothing was done
    resumed_from: tuple[str, int] | None = None  # resume: the checkpoint folder and its env step


def prepare_folder(run_dir: Path, overwrite: bool) -> None:
    if holds_files(run_dir):
        if not overwrite:
            raise RunFolderError(
                f"{run_dir} already holds files; pick another --out, continue it with "
                f"`dqnlab resume {run_dir}`, or pass --overwrite to replace it"
            )
        if not (run_dir / "config.yaml").exists():
            raise RunFolderError(f"{run_dir} is not a run folder (no config.yaml); refusing to delete it")
        empty_but_lock(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)


def check_config(cfg: RunConfig) -> None:
    """The errors a config can only show against its environment and network, before any file is written."""
    obs_space, n_actions = check_env(cfg.env)
    try:
        build_qnet(cfg.net, obs_space.shape, n_actions, cfg.agent)
    except ValueError as err:
        raise ConfigError(f"net: {err}") from None
    if cfg.net.family == "conv1d":
        check_scan_layout(cfg, obs_space.shape)
    if cfg.replay.demonstrations:
        from dqnlab.envs.demos import check_demonstrator

        try:
            check_demonstrator(cfg.env.id, cfg.replay.demonstrator, cfg.env.kwargs)
        except ValueError as err:
            raise ConfigError(str(err)) from None
    if cfg.train.device == "cuda":
        resolve_device("cuda")
    if cfg.train.tensorboard:
        from dqnlab.training.tensorboard import require_tensorboard

        require_tensorboard()


def check_scan_layout(cfg: RunConfig, obs_shape: tuple[int, ...]) -> None:
    """A conv1d network on CrowdNav must read the env's scans as they are: its beams and scans (net.conv1d_beams,
    net.conv1d_scans, or what the observation's size gives) must be the env's num_beams and lidar_history (the
    product alone could agree with the wrong pair)."""
    from dqnlab.envs.crowdnav import ENV_ID
    from dqnlab.envs.crowdnav.env import settings_of
    from dqnlab.nets.conv1d import layout

    if cfg.env.id != ENV_ID:
        return
    try:
        s = settings_of(cfg.env.kwargs)
    except (TypeError, ValueError):  # check_env has made this env, so only options it takes elsewhere remain
        return
    beams, scans, _ = layout(cfg.net, obs_shape)
    if (beams, scans) != (s.num_beams, s.lidar_history):
        raise ConfigError(
            f"net: the conv1d network reads {scans} scans of {beams} beams (net.conv1d_scans, net.conv1d_beams) "
            f"but the env gives lidar_history = {s.lidar_history} scans of num_beams = {s.num_beams}; set "
            f"net.conv1d_beams={s.num_beams} net.conv1d_scans={s.lidar_history}")


def run(config: RunConfig | str | Path, out_dir: str | Path | None = None, *, progress: bool = True,
        overwrite: bool = False, pause_at: int | None = None, on_eval: OnEval | None = None) -> RunResult:
    """Train a config (a RunConfig, preset name or YAML path) into ``out_dir`` (default ``runs/<name>``, or
    ``runs/<file stem>`` for a YAML path). Refuses (RunFolderError) a folder another process is writing.
    ``pause_at``: stop after that many env steps, checkpointed, for ``resume`` to continue (train in chunks).
    ``on_eval``: see ``training.loop.loop`` (a search stops a hopeless run through it)."""
    cfg = config if isinstance(config, RunConfig) else load_config(config)
    check_config(cfg)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(config, cfg)
    with locked(run_dir):  # before --overwrite deletes anything: a folder still being written is refused
        prepare_folder(run_dir, overwrite)
        return RunResult(run_dir, loop(assemble(cfg, run_dir, progress=progress), pause_at, on_eval))


# What a checkpoint's arrays are shaped by: a resume may not change them (the weights, the optimizer's state, the
# replay and the loop's saved observations would no longer fit).
FROZEN_ON_RESUME = ("seed", "env", "net", "replay.kind", "replay.capacity", "replay.frames", "agent.target",
                    "agent.n_step", "agent.optimizer", "agent.distributional", "agent.atoms", "agent.quantiles",
                    "agent.iqn_embedding")


def _at(data: dict[str, Any], dotted: str) -> Any:
    for key in dotted.split("."):
        data = data.get(key) if isinstance(data, dict) else None
    return data


def resume_config(cfg: RunConfig, overrides: list[str]) -> RunConfig:
    """The run's config with ``--set`` overrides, validated as train's are; a change to a field the checkpoint
    is shaped by (FROZEN_ON_RESUME) is a ConfigError naming it."""
    old = cfg.model_dump(mode="json")
    new_cfg = validate(apply_overrides(cfg.model_dump(mode="json"), overrides))
    new = new_cfg.model_dump(mode="json")
    for field in FROZEN_ON_RESUME:
        if _at(old, field) != _at(new, field):
            raise ConfigError(
                f"resume --set: {field} cannot change on resume (the checkpoint was made with {field} = "
                f"{_at(old, field)!r}, the override asks for {_at(new, field)!r}); fields that may change: "
                "train.*, explore.*, agent fields other than target, n_step and optimizer, replay fields other "
                "than kind, capacity and frames. Train a new run for the rest.")
    check_config(new_cfg)
    return new_cfg


def resume(run_dir: str | Path, *, overrides: list[str] | None = None, progress: bool = True,
           pause_at: int | None = None) -> RunResult:
    """Continue a run from its newest readable checkpoint to its configured end. ``overrides``: ``--set``
    changes to its config (e.g. ``train.total_steps=200000`` trains a finished run longer), written to the run
    folder's config.yaml before it goes on. Refuses (RunFolderError) a folder another process is writing."""
    run_dir = Path(run_dir)
    read_run_config(run_dir)  # not a run folder: say so before a lock file is made in it
    with locked(run_dir):
        return _resume_locked(run_dir, overrides, progress, pause_at)


def _resume_locked(run_dir: Path, overrides: list[str] | None, progress: bool, pause_at: int | None) -> RunResult:
    cfg = read_run_config(run_dir)
    if overrides:
        cfg = resume_config(cfg, overrides)
    checkpoint = ckpt.load_latest(run_dir / "checkpoints")
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    finished = summary.get("status") == "finished" and summary.get("env_steps") == checkpoint.step
    if finished and not overrides:
        return RunResult(run_dir, summary, note="the run has already finished; nothing to resume (--set "
                                                "train.total_steps=N trains it longer)")
    if overrides:
        atomic_write_text(run_dir / "config.yaml", dump_yaml(cfg))
    parts = assemble(cfg, run_dir, progress=progress)
    parts.restored = state.restore(parts, checkpoint)
    parts.progress.message(f"resuming from {checkpoint.path} (env step {checkpoint.step})")
    fresh = None if checkpoint.meta.get("env_snapshot") else snapshot.NOT_CAPTURED.format(env=cfg.env.id)
    if fresh:
        parts.progress.message(f"note: {fresh}")
    truncate_to_checkpoint(run_dir, cfg, parts.c.episodes, checkpoint.step)
    return RunResult(run_dir, loop(parts, pause_at), note=fresh, resumed_from=(str(checkpoint.path), checkpoint.step))


__all__ = ["run", "resume", "RunResult", "RunFolderError", "RunStopped", "ConfigError"]
