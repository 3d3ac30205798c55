"""A run's state between steps: its counters, and saving and restoring all of it in checkpoints.

A checkpoint (``checkpoint.py`` writes the files) holds the online and target weights, the optimizer, both
random generators (and a noisy network's own), the Counters, the replay buffer where ``train.save_replay`` says
so, and the loop's own state (observations, autoreset mask, episode tallies, n-step windows) with the environments'
snapshot where one can be taken. With all of them back a resumed run is bit for bit the uninterrupted one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dqnlab.envs import snapshot
from dqnlab.io import atomic_write, atomic_write_json
from dqnlab.training import checkpoint as ckpt


@dataclass
class Counters:
    """Everything that moves during a run besides weights, optimizer and replay. Saved in every checkpoint."""

    env_steps: int = 0
    episodes: int = 0
    evals: int = 0
    next_eval_at: int = 0
    best_eval_mean: float | None = None  # the mean return of the best evaluation (by train.stop_metric)
    best_eval_score: float | None = None  # its mean score
    best_eval_step: int | None = None
    last_eval_mean: float | None = None
    last_eval_score: float | None = None
    last_eval_min: float | None = None  # the worst episode of the last evaluation
    last_eval_step: int | None = None
    solved_at_step: int | None = None
    solved_at_train_s: float | None = None
    eval_streak: int = 0
    episode_streak: int = 0
    last_loss: float | None = None
    train_wall_s: float = 0.0  # time spent collecting and learning (not evaluating, not checkpointing)
    wall_s: float = 0.0
    resumes: int = 0
    learn_resume_at: int = 0  # after a resume without the replay, refill this far before learning again
    skipped_updates: int = 0  # gradient steps not taken while the buffer was too small to sample
    fitted_episodes: int = 0  # train.update = 'episode_end': the episodes counted at the last fit
    stop_reason: str | None = None
    recent_returns: list[float] = field(default_factory=list)
    stop_window: list[float] = field(default_factory=list)  # the last train.stop_mean_episodes stop metrics


@dataclass
class Restored:
    """What a checkpoint brought back besides the learner: the loop's arrays and the environments' snapshot,
    present only when the replay came back too (then the run goes on exactly)."""

    loop: dict[str, np.ndarray] | None
    env_meta: dict[str, Any] | None


def save(run: Any, status: str) -> Path:
    """Write a checkpoint of ``run`` (a training.parts.Parts) at its current env step."""
    agent, c = run.agent, run.c
    weights = {**ckpt.module_tensors(agent.online, "online"), **ckpt.module_tensors(agent.target, "target")}
    opt_tensors, opt_meta = ckpt.optimizer_to_files(agent.optimizer)
    state_tensors = {**opt_tensors, "rng.torch": torch.get_rng_state(), **agent.generator_tensors()}
    c.recent_returns = c.recent_returns[-100:]
    state = {
        "counters": c.__dict__,
        "updates": agent.updates,
        "optimizer": opt_meta,
        "rng": {"numpy": run.rng.bit_generator.state},
        "config": run.cfg.model_dump(mode="json"),
    }
    npz: dict[str, dict[str, np.ndarray]] = {}
    if run.save_replay:
        npz["replay"] = run.replay.state_arrays()
    if run.collector.obs is not None:
        npz["loop"], state["env_snapshot"] = loop_arrays(run)
    return ckpt.save_checkpoint(run.ckpt_dir, c.env_steps, weights, state_tensors, state, npz,
                                run.cfg.train.keep_checkpoints)


def loop_arrays(run: Any) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
    """The loop's own state between steps (observations, episode tallies) and the environments' snapshot."""
    arrays = {**run.collector.state_arrays(), **{f"ep.{k}": v for k, v in run.stats.state_arrays().items()}}
    snap = snapshot.capture(run.envs)
    if snap is None:
        return arrays, None
    arrays.update({f"env.{k}": v for k, v in snap[0].items()})
    return arrays, snap[1]


def restore(run: Any, checkpoint: ckpt.Checkpoint) -> Restored:
    """Load a checkpoint into ``run``: weights, optimizer, generators, counters and (if saved) the replay."""
    meta = checkpoint.meta
    src = str(checkpoint.path)
    agent = run.agent
    ckpt.load_module_tensors(agent.online, checkpoint.weights, "online", src)
    ckpt.load_module_tensors(agent.target, checkpoint.weights, "target", src)
    try:
        ckpt.optimizer_from_files(agent.optimizer, checkpoint.state_tensors, meta["optimizer"])
        torch.set_rng_state(checkpoint.state_tensors["rng.torch"])
        agent.load_generator_tensors(checkpoint.state_tensors)
        run.rng.bit_generator.state = meta["rng"]["numpy"]
        agent.updates = int(meta["updates"])
        counters = Counters(**meta["counters"])
    except (KeyError, ValueError, TypeError) as err:
        raise ckpt.CheckpointError(f"{src}: damaged training state ({err!r})") from None
    arrays = checkpoint.arrays("replay")
    loop = checkpoint.arrays("loop")
    exact = loop is not None and arrays is not None and meta.get("env_snapshot") is not None
    if arrays is not None:
        try:
            run.replay.load_state_arrays(arrays)
        except (KeyError, ValueError) as err:
            raise ckpt.CheckpointError(f"{src}/replay.npz: {err}") from None
    else:  # the buffer was not saved: refill it before learning again
        counters.learn_resume_at = counters.env_steps + run.cfg.train.learning_starts
    counters.resumes += 1
    counters.stop_reason = None
    vars(run.c).update(vars(counters))  # in place: the judge and the learner hold the same Counters
    return Restored(loop, meta["env_snapshot"]) if exact else Restored(None, None)


def restore_loop(run: Any, restored: Restored) -> None:
    """Put the environments, the observations, the episode tallies and the n-step windows back as they were."""
    arrays = restored.loop
    env_arrays = {k[len("env."):]: v for k, v in arrays.items() if k.startswith("env.")}
    try:
        snapshot.restore(run.envs, env_arrays, restored.env_meta)
        run.collector.load_state_arrays(arrays)
        run.stats.load_state_arrays({k[len("ep."):]: v for k, v in arrays.items() if k.startswith("ep.")})
    except (KeyError, ValueError) as err:
        raise ckpt.CheckpointError(f"{run.ckpt_dir}: the saved loop state does not fit ({err})") from None


def save_best(ckpt_dir: Path, online: torch.nn.Module, step: int, mean: float, score: float) -> None:
    """best.safetensors (the online weights of the best evaluation) and best.json (its step, return, score)."""
    from safetensors.torch import save_file

    ckpt_dir.mkdir(parents=True, exist_ok=True)
    tensors = ckpt.module_tensors(online, "online")
    atomic_write(ckpt_dir / "best.safetensors", lambda tmp: save_file(tensors, str(tmp)))
    atomic_write_json(ckpt_dir / "best.json", {"step": step, "eval_mean": mean, "eval_score": score})
