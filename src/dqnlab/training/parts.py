"""A run's parts, built from its config: environments, replay, agent, evaluator, and the collector, learner,
judge and reward transform that the loop (``loop.py``) drives. ``assemble`` is the only place they are made."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dqnlab.agent.dqn import DQNAgent, resolve_device
from dqnlab.config import ConfigError, RunConfig, dump_yaml
from dqnlab.envs import EpisodeStats, families_for, inspect_env, make_vec_env, require_next_step_autoreset
from dqnlab.envs.masks import MaskReader, probe, single_source
from dqnlab.io import atomic_write_text
from dqnlab.replay import PrioritizedReplay, UniformReplay
from dqnlab.replay.nstep import NStepFolder
from dqnlab.training import faults, state
from dqnlab.training.collect import Collector
from dqnlab.training.evaluate import Evaluator
from dqnlab.training.judge import Judge
from dqnlab.training.learn import Learner
from dqnlab.training.log import Progress
from dqnlab.training.records import write_summary
from dqnlab.training.rewards import make_transform

AUTO_REPLAY_LIMIT_BYTES = 1 << 30


def stores_frames(cfg: RunConfig, obs_shape: tuple[int, ...], obs_dtype: np.dtype) -> bool:
    """replay.frames, or by default: yes for uint8 stacks (k, H, W) with k <= 16 (Atari's 4 x 84 x 84)."""
    if cfg.replay.frames is not None:
        if cfg.replay.frames and len(obs_shape) < 3:
            raise ConfigError(f"replay.frames = true needs stacked frames (k, H, W); {cfg.env.id}'s observations "
                              f"have shape {obs_shape} (allowed here: false or null)")
        return cfg.replay.frames
    return np.dtype(obs_dtype) == np.uint8 and len(obs_shape) == 3 and obs_shape[0] <= 16


def make_replay(cfg: RunConfig, obs_shape: tuple[int, ...], obs_dtype: np.dtype, num_envs: int = 1,
                mask_actions: int = 0) -> UniformReplay:
    """The configured replay; prioritized replay anneals beta to 1 over the run's expected gradient steps.
    ``mask_actions``: the number of actions where the environment gives action masks (each transition keeps its
    next state's), else 0."""
    r, tc = cfg.replay, cfg.train
    folded = cfg.agent.target != "td"  # n-step and Monte-Carlo transitions carry discounts of their own
    frames = stores_frames(cfg, obs_shape, obs_dtype)
    # the recent frames a new one is compared with: both stacks of a few transitions of every copy, and n-step's
    # gap between obs and next_obs
    horizon = cfg.agent.n_step if cfg.agent.target == "nstep" else 1
    window = 2 * (2 * obs_shape[0] + horizon) * num_envs if frames else 0
    demo_flags = cfg.agent.demo_margin > 0  # the large-margin loss needs to know which are demonstrations
    if r.kind == "uniform":
        return UniformReplay(r.capacity, obs_shape, obs_dtype, cfg.agent.gamma, variable_discount=folded,
                             frames=frames, frame_window=window, mask_actions=mask_actions, demo_flags=demo_flags)
    updates = max(1, (tc.total_steps - tc.learning_starts) // tc.train_freq * tc.gradient_steps)
    return PrioritizedReplay(r.capacity, obs_shape, obs_dtype, cfg.agent.gamma, alpha=r.alpha, beta=r.beta,
                             eps=r.priority_eps, beta_steps=updates, variable_discount=folded, frames=frames,
                             frame_window=window, mask_actions=mask_actions, demo_flags=demo_flags)


@dataclass
class Parts:
    """Everything one run holds while it trains."""

    cfg: RunConfig
    run_dir: Path
    rng: np.random.Generator
    envs: Any
    n_actions: int
    replay: UniformReplay
    agent: DQNAgent
    evaluator: Evaluator
    c: state.Counters
    progress: Progress
    stats: EpisodeStats
    collector: Collector
    learner: Learner
    judge: Judge
    transform: Any  # step -> (reward learned, terminal learned): rewards.make_transform
    save_replay: bool = True
    restored: state.Restored | None = None  # what a checkpoint brought back for the loop to put in place

    @property
    def ckpt_dir(self) -> Path:
        return self.run_dir / "checkpoints"

    def save(self, status: str) -> Path:
        """A checkpoint, then summary.json."""
        path = state.save(self, status)
        self.write_summary(status)
        return path

    def write_summary(self, status: str) -> dict[str, Any]:
        return write_summary(self.run_dir, self.cfg, self.c, self.agent.updates, status)

    def try_summary(self, status: str) -> None:
        try:
            self.write_summary(status)
        except OSError:
            pass

    def environment_fault(self, where: str, err: Exception) -> Exception:
        return faults.environment_fault(self.run_dir, where, self.c.env_steps, err,
                                        lambda: self.save("environment error"))

    def write_guard(self):
        return faults.write_guard(self.run_dir, lambda: self.c.env_steps)


def decide_save_replay(cfg: RunConfig, replay: UniformReplay, progress: Progress) -> bool:
    """train.save_replay, or by default: yes for vector observations under 1 GiB, no for pixels, saying so."""
    if cfg.train.save_replay is not None:
        return cfg.train.save_replay
    if replay.obs_dtype != np.uint8 and replay.nbytes <= AUTO_REPLAY_LIMIT_BYTES:
        return True
    progress.message(
        f"note: checkpoints leave out the replay buffer (it would take {replay.nbytes / 2**30:.2f} GiB "
        "once full); a resume refills it first. train.save_replay=true keeps it, and makes resume exact.")
    return False


def assemble(cfg: RunConfig, run_dir: Path, progress: bool = True) -> Parts:
    """Build a run's parts (writing config.yaml into ``run_dir`` if it is not there yet). The order of the
    seeding and construction below fixes the run's random draws: keep it."""
    if not (run_dir / "config.yaml").exists():
        atomic_write_text(run_dir / "config.yaml", dump_yaml(cfg))
    torch.set_num_threads(cfg.train.torch_threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    # one copy made to check the spaces, and asked where it gives action masks (env.action_mask off: not asked)
    obs_space, n_actions, single_masks = inspect_env(cfg.env, None if cfg.env.action_mask == "off" else single_source)
    obs_shape = tuple(obs_space.shape)
    envs = make_vec_env(cfg.env)
    require_next_step_autoreset(envs)
    num_envs = envs.num_envs
    obs_dtype = np.uint8 if obs_space.dtype == np.uint8 else np.float32
    mask_source = probe(cfg.env, envs, single_masks)  # env.action_mask: where the environment gives masks, if it does
    replay = make_replay(cfg, obs_shape, obs_dtype, num_envs, n_actions if mask_source else 0)
    a = cfg.agent
    folder = None if a.target == "td" else NStepFolder(num_envs, a.n_step if a.target == "nstep" else None, a.gamma)
    agent = DQNAgent(cfg.agent, cfg.net, obs_shape, n_actions, resolve_device(cfg.train.device))
    evaluator = Evaluator(cfg.env, cfg.train.eval_episodes, masks=mask_source)
    c = state.Counters(next_eval_at=cfg.train.eval_every)
    bar = Progress(cfg.train.total_steps, enabled=progress)
    save_replay = decide_save_replay(cfg, replay, bar)
    return Parts(
        cfg=cfg, run_dir=run_dir, rng=rng, envs=envs, n_actions=n_actions, replay=replay, agent=agent,
        evaluator=evaluator, c=c, progress=bar, stats=EpisodeStats(num_envs, families_for(cfg.env), n_actions),
        collector=Collector(envs, agent, replay, folder, rng, obs_shape, with_values=cfg.train.record_values,
                            masks=None if mask_source is None else MaskReader(envs, mask_source, n_actions)),
        learner=Learner(cfg, agent, replay, rng, c), judge=Judge(cfg.train, c), transform=make_transform(cfg.env),
        save_replay=save_replay)
