"""The run loop: collect with epsilon-greedy actions, store, learn, evaluate, stop, checkpoint.

``run(config, out_dir)`` is a plain top-level function (DESIGN convention 11): everything it does comes from the
config, and everything it learns lands in the run folder:

    config.yaml    the resolved config
    metrics.csv    a row per training episode: episode, step, return, length, epsilon, loss, wall_s, score,
                   train_return (the reward learned from, when shaped), max_position (MountainCar),
                   variability (count of the most common action / length: 001), top_action (its index),
                   distance, time, fell, finished (where the env's info has them: QWOP)
    evals.csv      a row per greedy evaluation: step, mean, std, min, max, episodes, train_wall_s, score_mean,
                   score_std (return and score kept apart; see dqnlab.envs.stats), and where the env's info has
                   them (QWOP) distance_mean, distance_max, finished and fell (shares of the episodes),
                   finish_time (the fastest finishing episode's race time)
    summary.json   env_steps, wall_s, steps_per_s, final_eval_mean, final_eval_score, best_eval_mean,
                   solved_at_step, status...
    checkpoints/   step_<N>/ (see checkpoint.py), latest.json, best.safetensors + best.json
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dqnlab._version import __version__
from dqnlab.agent.dqn import DQNAgent, resolve_device
from dqnlab.agent.explore import epsilon as epsilon_at
from dqnlab.config import ConfigError, RunConfig, dump_yaml, load_config
from dqnlab.envs import EpisodeStats, check_env, make_vec_env, require_next_step_autoreset, snapshot
from dqnlab.envs.stats import seed2_speed_reward
from dqnlab.errors import RunFolderError, RunStopped
from dqnlab.io import atomic_write, atomic_write_json, atomic_write_text
from dqnlab.nets import build_qnet
from dqnlab.replay import PrioritizedReplay, UniformReplay
from dqnlab.replay.nstep import NStepFolder, discounted_sums
from dqnlab.training import checkpoint as ckpt
from dqnlab.training.evaluate import Evaluator, eval_seed, read_run_config
from dqnlab.training.log import EVALS_COLUMNS, METRICS_COLUMNS, VALUES_COLUMNS, CsvLog, Progress, truncate_csv

AUTO_REPLAY_LIMIT_BYTES = 1 << 30


@dataclass
class RunResult:
    run_dir: Path
    summary: dict[str, Any]
    note: str | None = None  # e.g. why nothing was done


@dataclass
class Counters:
    """Everything that moves during a run besides weights, optimizer and replay. Saved in every checkpoint."""

    env_steps: int = 0
    episodes: int = 0
    evals: int = 0
    next_eval_at: int = 0
    best_eval_mean: float | None = None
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
    stop_reason: str | None = None
    recent_returns: list[float] = field(default_factory=list)


class _StopFlag:
    """Ctrl-C (SIGINT) or SIGTERM asks the loop to stop at the next step boundary, after a checkpoint; a second
    Ctrl-C interrupts at once."""

    def __init__(self) -> None:
        self.requested = False
        self._old: dict[int, Any] = {}

    def _handle(self, signum, frame):  # noqa: ARG002
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> _StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: no handlers, the loop runs to its end
                pass
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class ValueRecorder:
    """values.csv for study 000's plot: per step, the predicted Q of the action taken and the discounted return
    that followed, written when the episode ends. Episodes in flight at a resume are left out (their start is
    not known)."""

    def __init__(self, path: Path, num_envs: int, gamma: float, skip_in_flight: bool):
        self.log = CsvLog(path, VALUES_COLUMNS)
        self.gamma = gamma
        self.q: list[list[float]] = [[] for _ in range(num_envs)]
        self.r: list[list[float]] = [[] for _ in range(num_envs)]
        self.skip = np.full(num_envs, skip_in_flight)

    def push(self, q_taken, reward, done, valid, episodes_before: int) -> None:
        ended = 0
        for i in np.flatnonzero(valid):
            self.q[i].append(float(q_taken[i]))
            self.r[i].append(float(reward[i]))
            if done[i]:
                ended += 1
                if not self.skip[i]:
                    returns = discounted_sums(np.array(self.r[i]), self.gamma)
                    for t, (q, g) in enumerate(zip(self.q[i], returns, strict=True)):
                        self.log.write({"episode": episodes_before + ended, "t": t, "q_taken": q, "return": g})
                self.q[i], self.r[i], self.skip[i] = [], [], False

    def close(self) -> None:
        self.log.close()


def stores_frames(cfg: RunConfig, obs_shape: tuple[int, ...], obs_dtype: np.dtype) -> bool:
    """replay.frames, or by default: yes for uint8 stacks (k, H, W) with k <= 16 (Atari's 4 x 84 x 84)."""
    if cfg.replay.frames is not None:
        if cfg.replay.frames and len(obs_shape) < 3:
            raise ConfigError(f"replay.frames = true needs stacked frames (k, H, W); {cfg.env.id}'s observations "
                              f"have shape {obs_shape} (allowed here: false or null)")
        return cfg.replay.frames
    return np.dtype(obs_dtype) == np.uint8 and len(obs_shape) == 3 and obs_shape[0] <= 16


def make_replay(cfg: RunConfig, obs_shape: tuple[int, ...], obs_dtype: np.dtype, num_envs: int = 1) -> UniformReplay:
    """The configured replay; prioritized replay anneals beta to 1 over the run's expected gradient steps."""
    r, tc = cfg.replay, cfg.train
    folded = cfg.agent.target != "td"  # n-step and Monte-Carlo transitions carry discounts of their own
    frames = stores_frames(cfg, obs_shape, obs_dtype)
    # the recent frames a new one is compared with: both stacks of a few transitions of every copy, and n-step's
    # gap between obs and next_obs
    horizon = cfg.agent.n_step if cfg.agent.target == "nstep" else 1
    window = 2 * (2 * obs_shape[0] + horizon) * num_envs if frames else 0
    if r.kind == "uniform":
        return UniformReplay(r.capacity, obs_shape, obs_dtype, cfg.agent.gamma, variable_discount=folded,
                             frames=frames, frame_window=window)
    updates = max(1, (tc.total_steps - tc.learning_starts) // tc.train_freq * tc.gradient_steps)
    return PrioritizedReplay(r.capacity, obs_shape, obs_dtype, cfg.agent.gamma, alpha=r.alpha, beta=r.beta,
                             eps=r.priority_eps, beta_steps=updates, variable_discount=folded, frames=frames,
                             frame_window=window)


class Trainer:
    """One run: builds the parts from the config, then ``loop`` runs it. Internal to ``run``/``resume``."""

    def __init__(self, cfg: RunConfig, run_dir: Path, progress: bool = True):
        self.cfg = cfg
        self.run_dir = run_dir
        self.ckpt_dir = run_dir / "checkpoints"
        if not (run_dir / "config.yaml").exists():
            atomic_write_text(run_dir / "config.yaml", dump_yaml(cfg))
        torch.set_num_threads(cfg.train.torch_threads)
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        obs_space, self.n_actions = check_env(cfg.env)
        self.obs_shape = tuple(obs_space.shape)
        self.envs = make_vec_env(cfg.env)
        require_next_step_autoreset(self.envs)
        self.num_envs = self.envs.num_envs
        obs_dtype = np.uint8 if obs_space.dtype == np.uint8 else np.float32
        self.replay = make_replay(cfg, self.obs_shape, obs_dtype, self.num_envs)
        self.folder = None if cfg.agent.target == "td" else NStepFolder(
            self.num_envs, cfg.agent.n_step if cfg.agent.target == "nstep" else None, cfg.agent.gamma)
        self.agent = DQNAgent(cfg.agent, cfg.net, self.obs_shape, self.n_actions, resolve_device(cfg.train.device))
        self.evaluator = Evaluator(cfg.env, cfg.train.eval_episodes)
        self.c = Counters(next_eval_at=cfg.train.eval_every)
        self.progress = Progress(cfg.train.total_steps, enabled=progress)
        self.save_replay = self._decide_save_replay()
        self._obs: np.ndarray | None = None  # the loop's state between steps, for checkpoints
        self._prev_done: np.ndarray | None = None
        self._lives: np.ndarray | None = None  # env.atari.terminal_on_life_loss: lives after the last step
        self._stats = EpisodeStats(self.num_envs, cfg.env.id, self.n_actions)
        self._resume_loop: tuple[dict[str, np.ndarray], dict[str, Any]] | None = None
        self.tb = None  # TensorBoardLog, with train.tensorboard

    def _decide_save_replay(self) -> bool:
        """train.save_replay, or by default: yes for vector observations under 1 GiB, no for pixels, saying so."""
        if self.cfg.train.save_replay is not None:
            return self.cfg.train.save_replay
        if self.replay.obs_dtype != np.uint8 and self.replay.nbytes <= AUTO_REPLAY_LIMIT_BYTES:
            return True
        self.progress.message(
            f"note: checkpoints leave out the replay buffer (it would take {self.replay.nbytes / 2**30:.2f} GiB "
            "once full); a resume refills it first. train.save_replay=true keeps it, and makes resume exact.")
        return False

    # ------------------------------------------------------------------ checkpoint state

    def _state(self) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], dict[str, Any]]:
        weights = {**ckpt.module_tensors(self.agent.online, "online"),
                   **ckpt.module_tensors(self.agent.target, "target")}
        opt_tensors, opt_meta = ckpt.optimizer_to_files(self.agent.optimizer)
        state_tensors = {**opt_tensors, "rng.torch": torch.get_rng_state()}
        c = self.c
        c.recent_returns = c.recent_returns[-100:]
        state = {
            "counters": c.__dict__,
            "updates": self.agent.updates,
            "optimizer": opt_meta,
            "rng": {"numpy": self.rng.bit_generator.state},
            "config": self.cfg.model_dump(mode="json"),
        }
        return weights, state_tensors, state

    def _loop_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any] | None]:
        """The loop's own state between steps (observations, episode tallies) and the environments' snapshot."""
        arrays = {"obs": self._obs, "prev_done": self._prev_done,
                  **{f"ep.{k}": v for k, v in self._stats.state_arrays().items()}}
        if self.folder is not None:
            arrays.update({f"nstep.{k}": v for k, v in
                           self.folder.state_arrays(self.obs_shape, self.replay.obs_dtype).items()})
        snap = snapshot.capture(self.envs)
        if snap is None:
            return arrays, None
        arrays.update({f"env.{k}": v for k, v in snap[0].items()})
        return arrays, snap[1]

    def save(self, status: str) -> Path:
        weights, state_tensors, state = self._state()
        npz: dict[str, dict[str, np.ndarray]] = {}
        if self.save_replay:
            npz["replay"] = self.replay.state_arrays()
        if self._obs is not None:
            npz["loop"], state["env_snapshot"] = self._loop_arrays()
        path = ckpt.save_checkpoint(self.ckpt_dir, self.c.env_steps, weights, state_tensors, state,
                                    npz, self.cfg.train.keep_checkpoints)
        self.write_summary(status)
        return path

    def restore(self, checkpoint: ckpt.Checkpoint) -> None:
        meta = checkpoint.meta
        src = str(checkpoint.path)
        ckpt.load_module_tensors(self.agent.online, checkpoint.weights, "online", src)
        ckpt.load_module_tensors(self.agent.target, checkpoint.weights, "target", src)
        try:
            ckpt.optimizer_from_files(self.agent.optimizer, checkpoint.state_tensors, meta["optimizer"])
            torch.set_rng_state(checkpoint.state_tensors["rng.torch"])
            self.rng.bit_generator.state = meta["rng"]["numpy"]
            self.agent.updates = int(meta["updates"])
            self.c = Counters(**meta["counters"])
        except (KeyError, ValueError, TypeError) as err:
            raise ckpt.CheckpointError(f"{src}: damaged training state ({err!r})") from None
        arrays = checkpoint.arrays("replay")
        loop = checkpoint.arrays("loop")
        if loop is not None and arrays is not None and meta.get("env_snapshot") is not None:
            # the buffer, the environments and the loop are all back: the run goes on exactly
            self._resume_loop = (loop, meta["env_snapshot"])
        if arrays is not None:
            try:
                self.replay.load_state_arrays(arrays)
            except (KeyError, ValueError) as err:
                raise ckpt.CheckpointError(f"{src}/replay.npz: {err}") from None
        else:  # the buffer was not saved: refill it before learning again
            self.c.learn_resume_at = self.c.env_steps + self.cfg.train.learning_starts
        self.c.resumes += 1
        self.c.stop_reason = None

    # ------------------------------------------------------------------ faults

    def _last_good(self) -> str:
        latest = ckpt.latest_name(self.ckpt_dir)
        if latest is None:
            return "No checkpoint was written before it."
        return f"The last good checkpoint is {self.ckpt_dir / latest}."

    def _try_summary(self, status: str) -> None:
        try:
            self.write_summary(status)
        except OSError:
            pass

    def _environment_fault(self, where: str, err: Exception) -> RunStopped:
        """Checkpoint the last good state (nothing of the failed step was stored) and describe the fault."""
        try:
            self.save("environment error")
            saved = f"A checkpoint of the last good state is in {self.ckpt_dir}; fix the environment and " \
                    f"`dqnlab resume {self.run_dir}` continues from it."
        except OSError as write_err:
            saved = f"Writing a checkpoint failed too ({write_err}). {self._last_good()}"
        return RunStopped(f"the environment raised in {where} at env step {self.c.env_steps}: "
                          f"{type(err).__name__}: {err}. {saved}")

    @contextlib.contextmanager
    def _write_guard(self):
        """A failed write (full disk, read-only folder) stops the run in words; the previous checkpoint stays."""
        try:
            yield
        except OSError as err:
            what = err.filename or "a run file"
            raise RunStopped(f"could not write {what}: {err.strerror or err} (at env step {self.c.env_steps}). "
                             f"{self._last_good()} It is intact; free space or fix permissions, then "
                             f"`dqnlab resume {self.run_dir}`.") from err

    # ------------------------------------------------------------------ the records

    def write_summary(self, status: str) -> dict[str, Any]:
        c = self.c
        summary = {
            "status": status,
            "name": self.cfg.name,
            "env_id": self.cfg.env.id,
            "seed": self.cfg.seed,
            "env_steps": c.env_steps,
            "episodes": c.episodes,
            "gradient_steps": self.agent.updates,
            "wall_s": round(c.wall_s, 3),
            "train_wall_s": round(c.train_wall_s, 3),
            "steps_per_s": round(c.env_steps / c.train_wall_s, 1) if c.train_wall_s > 0 else None,
            "final_eval_mean": c.last_eval_mean,
            "final_eval_score": c.last_eval_score,
            "final_eval_min": c.last_eval_min,
            "final_eval_step": c.last_eval_step,
            "best_eval_mean": c.best_eval_mean,
            "best_eval_step": c.best_eval_step,
            "solved_at_step": c.solved_at_step,
            "solved_at_train_s": c.solved_at_train_s,
            "stop_metric": self.cfg.train.stop_metric,
            "stop_reason": c.stop_reason,
            "resumes": c.resumes,
            "dqnlab_version": __version__,
        }
        atomic_write_json(self.run_dir / "summary.json", summary)
        return summary

    # ------------------------------------------------------------------ evaluation

    def evaluate(self) -> float:
        cfg = self.cfg
        try:
            result = self.evaluator.run(self.agent.greedy, eval_seed(cfg.seed, self.c.evals),
                                        cfg.explore.eval_epsilon, self.n_actions)
        except Exception as err:  # noqa: BLE001 - any error of the user's environment
            raise self._environment_fault("an evaluation episode's step or reset", err) from err
        c = self.c
        c.evals += 1
        mean = result.mean
        r = np.asarray(result.returns)
        c.last_eval_mean, c.last_eval_score, c.last_eval_step = mean, result.score_mean, c.env_steps
        c.last_eval_min = float(r.min())
        row = {"step": c.env_steps, "mean": mean, "std": float(r.std()), "min": float(r.min()),
               "max": float(r.max()), "episodes": len(r), "train_wall_s": round(c.train_wall_s, 3),
               "score_mean": result.score_mean, "score_std": float(np.std(result.scores)), **result.info_summary()}
        self.evals_log.write(row)
        if self.tb is not None:
            self.tb.evaluation(row)
        judged = result.score_mean if cfg.train.stop_metric == "score" else mean  # what "best" and "solved" mean
        if c.best_eval_mean is None or judged > c.best_eval_mean:
            c.best_eval_mean, c.best_eval_step = judged, c.env_steps
            self._save_best(judged)
        threshold = cfg.train.stop_threshold
        if threshold is not None:
            if judged >= threshold:
                c.eval_streak += 1
                if c.solved_at_step is None:
                    c.solved_at_step, c.solved_at_train_s = c.env_steps, round(c.train_wall_s, 3)
            else:
                c.eval_streak = 0
            if cfg.train.stop_after_evals and c.eval_streak >= cfg.train.stop_after_evals:
                c.stop_reason = (f"eval mean {cfg.train.stop_metric} >= {threshold} for {c.eval_streak} "
                                 "evaluations in a row")
        return mean

    def _save_best(self, mean: float) -> None:
        from safetensors.torch import save_file

        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        tensors = ckpt.module_tensors(self.agent.online, "online")
        atomic_write(self.ckpt_dir / "best.safetensors", lambda tmp: save_file(tensors, str(tmp)))
        atomic_write_json(self.ckpt_dir / "best.json", {"step": self.c.env_steps, "eval_mean": mean})

    # ------------------------------------------------------------------ the loop

    def _atari_learning(self, reward: np.ndarray, terminated: np.ndarray, valid: np.ndarray,
                        infos: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """env.atari: the reward learned (its sign, with clip_rewards) and the terminal learned (also a lost life,
        with terminal_on_life_loss; the game goes on, so the next transition is still a valid one)."""
        a = self.cfg.env.atari
        if a.clip_rewards:
            reward = np.sign(reward).astype(np.float32)
        if a.terminal_on_life_loss and "lives" in infos:
            lives = np.asarray(infos["lives"])
            if self._lives is not None:
                terminated = terminated | (valid & (lives < self._lives))
            self._lives = lives
        return reward, terminated

    def _episode_ended(self, row: dict[str, Any], eps: float) -> None:
        """``row``: the episode's return, length, train_return, score, max_position (EpisodeStats)."""
        c, tc = self.c, self.cfg.train
        c.episodes += 1
        c.recent_returns.append(row["return"])
        if len(c.recent_returns) > 200:
            del c.recent_returns[:100]
        row = {**row, "episode": c.episodes, "step": c.env_steps, "epsilon": round(eps, 5), "loss": c.last_loss,
               "wall_s": round(c.wall_s + time.perf_counter() - self._t_start, 3)}
        self.metrics_log.write(row)
        if self.tb is not None:
            self.tb.episode(row)
        if tc.stop_threshold is not None and tc.stop_after_episodes:
            won = row[tc.stop_metric] >= tc.stop_threshold
            c.episode_streak = c.episode_streak + 1 if won else 0
            if c.episode_streak >= tc.stop_after_episodes:
                c.stop_reason = (f"{tc.stop_metric} >= {tc.stop_threshold} for {c.episode_streak} episodes "
                                 "in a row")
        if tc.max_episodes is not None and c.episodes >= tc.max_episodes:
            c.stop_reason = c.stop_reason or f"reached train.max_episodes = {tc.max_episodes}"
        if tc.checkpoint_every_episodes and c.episodes % tc.checkpoint_every_episodes == 0:
            self._due_checkpoint = True

    def loop(self, pause_at: int | None = None) -> dict[str, Any]:
        """Run to the configured end (or an early stop). ``pause_at``: stop once this many env steps are done,
        as an interruption would (checkpoint, status 'interrupted'), so that ``resume`` continues."""
        cfg, tc, c = self.cfg, self.cfg.train, self.c
        agent, replay, rng = self.agent, self.replay, self.rng
        self.metrics_log = CsvLog(self.run_dir / "metrics.csv", METRICS_COLUMNS)
        self.evals_log = CsvLog(self.run_dir / "evals.csv", EVALS_COLUMNS)
        if tc.tensorboard:
            from dqnlab.training.tensorboard import TensorBoardLog

            self.tb = TensorBoardLog(self.run_dir)
        stats = self._stats
        values = ValueRecorder(self.run_dir / "values.csv", self.num_envs, cfg.agent.gamma,
                               skip_in_flight=c.env_steps > 0) if tc.record_values else None
        # A resume without an exact snapshot starts new episodes from seeds of its own, so no episode repeats.
        try:
            obs, _ = self.envs.reset(seed=cfg.seed + 7_919 * c.resumes)
        except Exception as err:  # noqa: BLE001 - any error of the user's environment
            raise self._environment_fault("reset()", err) from err
        prev_done = np.zeros(self.num_envs, dtype=bool)
        if self._resume_loop is not None:
            loop_arrays, env_meta = self._resume_loop
            env_arrays = {k[len("env."):]: v for k, v in loop_arrays.items() if k.startswith("env.")}
            try:
                snapshot.restore(self.envs, env_arrays, env_meta)
                obs, prev_done = loop_arrays["obs"].copy(), loop_arrays["prev_done"].copy()
                tallies = {k[len("ep."):]: v for k, v in loop_arrays.items() if k.startswith("ep.")}
                if not tallies:  # a checkpoint from before the score was kept
                    tallies = {"returns": loop_arrays["ep_returns"], "lengths": loop_arrays["ep_lengths"]}
                stats.load_state_arrays(tallies)
                if self.folder is not None:
                    self.folder.load_state_arrays(
                        {k[len("nstep."):]: v for k, v in loop_arrays.items() if k.startswith("nstep.")})
            except (KeyError, ValueError) as err:
                raise ckpt.CheckpointError(f"{self.ckpt_dir}: the saved loop state does not fit ({err})") from None
            self._resume_loop = None
        self._obs, self._prev_done = obs, prev_done
        if c.env_steps == 0:  # a checkpoint from the start, so that a kill at any moment leaves one to resume
            with self._write_guard():
                self.save("running")
        self._t_start = time.perf_counter()
        t_mark = self._t_start
        self._due_checkpoint = False
        status = "running"
        eps = epsilon_at(cfg.explore, c.env_steps, c.episodes, agent.updates)
        with _StopFlag() as stop, self._write_guard():
            try:
                while c.env_steps < tc.total_steps and c.stop_reason is None:
                    if stop.requested or (pause_at is not None and c.env_steps >= pause_at):
                        c.stop_reason = ("interrupted (Ctrl-C / SIGTERM)" if stop.requested
                                         else f"paused at env step {c.env_steps}")
                        status = "interrupted"
                        break
                    eps = epsilon_at(cfg.explore, c.env_steps, c.episodes, agent.updates)
                    if values is None:
                        actions = agent.act(obs, eps, rng)
                    else:
                        actions, q_taken = agent.act_with_values(obs, eps, rng)
                    try:
                        next_obs, reward, terminated, truncated, infos = self.envs.step(actions)
                    except Exception as err:  # noqa: BLE001 - any error of the user's environment
                        raise self._environment_fault("step()", err) from err
                    env_reward = reward
                    done = terminated | truncated
                    valid = ~prev_done  # NEXT_STEP autoreset: that step is a reset, not a transition
                    if cfg.env.reward == "seed2-speed":  # what is learned; the logged returns stay the env's
                        reward = seed2_speed_reward(next_obs, terminated)
                    if cfg.env.terminal_reward is not None:
                        reward = np.where(terminated, np.float32(cfg.env.terminal_reward), reward)
                    if cfg.env.atari is not None:  # what is learned; the episode and its return stay the game's
                        reward, learn_term = self._atari_learning(reward, terminated, valid, infos)
                    else:
                        learn_term = terminated
                    if self.folder is not None:  # n-step / Monte Carlo: store what the windows close
                        closed = self.folder.push(obs, actions, reward, next_obs, learn_term, truncated, valid)
                        if closed is not None:
                            replay.add(**closed)
                        c.env_steps += int(valid.sum())
                    elif valid.all():
                        replay.add(obs, actions, reward, next_obs, learn_term, truncated)
                        c.env_steps += self.num_envs
                    else:
                        replay.add(obs[valid], actions[valid], reward[valid], next_obs[valid],
                                   learn_term[valid], truncated[valid])
                        c.env_steps += int(valid.sum())
                    if values is not None:
                        values.push(q_taken, reward, done, valid, c.episodes)
                    ended = stats.update(env_reward, done, valid, train_reward=reward, next_obs=next_obs,
                                         terminated=terminated, actions=actions, infos=infos)
                    for row in ended.rows():
                        self._episode_ended(row, eps)
                    prev_done, obs = done, next_obs
                    self._obs, self._prev_done = obs, prev_done

                    self._learn_due()

                    now = time.perf_counter()
                    c.train_wall_s += now - t_mark
                    if tc.eval_every and c.env_steps >= c.next_eval_at:
                        while c.next_eval_at <= c.env_steps:
                            c.next_eval_at += tc.eval_every
                        mean = self.evaluate()
                        scored = f", score {c.last_eval_score:.2f}" if stats.mountaincar else ""
                        self.progress.message(f"eval at step {c.env_steps}: mean return {mean:.1f}{scored}")
                    if self._due_checkpoint:
                        self._due_checkpoint = False
                        self.save("running")
                    t_mark = time.perf_counter()
                    self.progress.update(c.env_steps, c.episodes, c.recent_returns, eps, c.last_loss)
            finally:
                c.wall_s += time.perf_counter() - self._t_start
                self._t_start = time.perf_counter()
        with self._write_guard():
            if status != "interrupted":
                if c.stop_reason is None:
                    c.stop_reason = f"reached train.total_steps = {tc.total_steps}"
                if c.last_eval_step != c.env_steps:
                    self.evaluate()
                status = "finished"
            c.wall_s += time.perf_counter() - self._t_start
            self.save(status)
        self.progress.close()
        self.metrics_log.close()
        self.evals_log.close()
        if self.tb is not None:
            self.tb.close()
        if values is not None:
            values.close()
        self.envs.close()
        self.evaluator.close()
        return self.write_summary(status)

    def _learn_due(self) -> None:
        """Gradient steps owed: ``gradient_steps`` every ``train_freq`` env steps from ``learning_starts`` on.
        Counted from the step counter, so a vector step of n transitions owes what n single steps would."""
        c, tc = self.c, self.cfg.train
        if c.env_steps < tc.learning_starts:
            return
        rounds = (c.env_steps - tc.learning_starts) // tc.train_freq + 1
        due = rounds * tc.gradient_steps - c.skipped_updates
        batch_size = self.cfg.replay.batch_size
        if c.env_steps < c.learn_resume_at or len(self.replay) < batch_size:
            c.skipped_updates += max(0, due - self.agent.updates)  # waived, not owed later in a burst
            return
        info = None
        prioritized = isinstance(self.replay, PrioritizedReplay)
        while self.agent.updates < due:
            batch = self.replay.sample(batch_size, self.rng)
            info = self.agent.learn(batch)
            if prioritized:
                self.replay.update_priorities(batch.indices, info.td_abs)
        if info is not None:  # read once per round: a non-finite loss stays non-finite
            loss = info.loss
            if not math.isfinite(loss):
                self._try_summary("diverged")
                advice = "lower agent.lr or clip harder (agent.max_grad_norm)"
                if self.cfg.agent.loss == "mse":
                    advice += ", or try agent.loss=huber"
                raise RunStopped(
                    f"the run diverged: the loss became {loss} at env step {c.env_steps} (gradient step "
                    f"{self.agent.updates}); nothing was saved after it. {self._last_good()} To go on, "
                    f"{advice}."
                )
            c.last_loss = loss


# ---------------------------------------------------------------- entry points


def _prepare_folder(run_dir: Path, overwrite: bool) -> None:
    if run_dir.exists() and any(run_dir.iterdir()):
        if not overwrite:
            raise RunFolderError(
                f"{run_dir} already holds files; pick another --out, continue it with "
                f"`dqnlab resume {run_dir}`, or pass --overwrite to replace it"
            )
        if not (run_dir / "config.yaml").exists():
            raise RunFolderError(f"{run_dir} is not a run folder (no config.yaml); refusing to delete it")
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)


def run(config: RunConfig | str | Path, out_dir: str | Path | None = None, *, progress: bool = True,
        overwrite: bool = False, pause_at: int | None = None) -> RunResult:
    """Train a config (a RunConfig, preset name or YAML path) into ``out_dir`` (default ``runs/<name>``).
    ``pause_at``: stop after that many env steps, checkpointed, for ``resume`` to continue (train in chunks)."""
    cfg = config if isinstance(config, RunConfig) else load_config(config)
    obs_space, n_actions = check_env(cfg.env)  # config errors before any file is written
    try:
        build_qnet(cfg.net, obs_space.shape, n_actions)
    except ValueError as err:
        raise ConfigError(f"net: {err}") from None
    if cfg.train.device == "cuda":
        resolve_device("cuda")
    if cfg.train.tensorboard:
        from dqnlab.training.tensorboard import require_tensorboard

        require_tensorboard()
    run_dir = Path(out_dir) if out_dir is not None else Path("runs") / cfg.name
    _prepare_folder(run_dir, overwrite)
    trainer = Trainer(cfg, run_dir, progress=progress)
    return RunResult(run_dir, trainer.loop(pause_at))


def resume(run_dir: str | Path, *, progress: bool = True, pause_at: int | None = None) -> RunResult:
    """Continue an interrupted run from its newest readable checkpoint to its configured end."""
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    checkpoint = ckpt.load_latest(run_dir / "checkpoints")
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {}
    if summary.get("status") == "finished" and summary.get("env_steps") == checkpoint.step:
        return RunResult(run_dir, summary, note="the run has already finished; nothing to resume")
    trainer = Trainer(cfg, run_dir, progress=progress)
    trainer.restore(checkpoint)
    step, episodes = checkpoint.step, trainer.c.episodes
    truncate_csv(run_dir / "metrics.csv", METRICS_COLUMNS, lambda r: int(r["episode"]) <= episodes)
    truncate_csv(run_dir / "evals.csv", EVALS_COLUMNS, lambda r: int(r["step"]) <= step)
    if (run_dir / "values.csv").exists():
        truncate_csv(run_dir / "values.csv", VALUES_COLUMNS, lambda r: int(r["episode"]) <= episodes)
    return RunResult(run_dir, trainer.loop(pause_at))


__all__ = ["run", "resume", "RunResult", "RunFolderError", "RunStopped", "ConfigError"]
