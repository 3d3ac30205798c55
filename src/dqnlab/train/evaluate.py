"""Greedy evaluation: run K episodes in parallel copies of the environment and report their returns and scores
(study 002's score on MountainCar-v0, the return elsewhere; see ``dqnlab.envs.stats``), and where the env's info
has them at an episode's end, its distance, race time, fell and finished (QWOP). Where the env reports
``success``, ``collision`` and ``timeout`` at an episode's end (dqnlab/CrowdNav-v0), the result also carries the
crowd-navigation literature's metrics (``crowd_metrics``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from dqnlab.config import EnvConfig, RunConfig, from_yaml_text
from dqnlab.envs import EpisodeStats, make_vec_env, require_next_step_autoreset
from dqnlab.train.checkpoint import CheckpointError, _read_tensors, load_latest, load_module_tensors

MAX_PARALLEL = 16  # copies stepped together while evaluating
CROWD_FLAGS = ("success", "collision", "timeout")
CROWD_INFO_KEYS = (*CROWD_FLAGS, "time", "path_length", "discomfort_steps")
INFO_KEYS = tuple(dict.fromkeys(EpisodeStats.INFO_KEYS + CROWD_INFO_KEYS))  # kept at each episode's end


def crowd_metrics(infos: dict[str, list], lengths: list[int]) -> dict[str, float | int | None]:
    """The standard metrics of crowd navigation from each episode's end-of-episode info: success, collision and
    timeout rates, mean time to the goal over the successes (s), mean path length (m; over all episodes and over
    the successes), and discomfort frequency: the share of all steps with a gap under 0.2 m to a pedestrian."""
    success = np.asarray(infos["success"], dtype=bool)
    n = len(success)

    def mean(key: str, mask: np.ndarray | None = None) -> float | None:
        if key not in infos:
            return None
        values = np.asarray(infos[key], dtype=np.float64)
        values = values if mask is None else values[mask]
        return float(values.mean()) if values.size else None

    steps = max(int(np.sum(lengths)), 1)
    discomfort = infos.get("discomfort_steps")
    return {
        "episodes": n,
        "success_rate": float(success.mean()) if n else 0.0,
        "collision_rate": float(np.mean(infos["collision"])) if n else 0.0,
        "timeout_rate": float(np.mean(infos["timeout"])) if n else 0.0,
        "mean_time_to_goal_s": mean("time", success),
        "mean_path_length_m": mean("path_length"),
        "mean_path_length_success_m": mean("path_length", success),
        "discomfort_frequency": None if discomfort is None else float(np.sum(discomfort)) / steps,
    }


@dataclass
class EvalResult:
    returns: list[float]
    lengths: list[int]
    seed: int
    scores: list[float]
    infos: dict[str, list] = field(default_factory=dict)  # per episode, the end-of-episode info the env reported

    @property
    def mean(self) -> float:
        return float(np.mean(self.returns))

    @property
    def std(self) -> float:
        return float(np.std(self.returns))

    @property
    def score_mean(self) -> float:
        return float(np.mean(self.scores))

    @property
    def crowd(self) -> dict[str, float | int | None] | None:
        """crowd_metrics of the episodes, where the env reported success, collision and timeout (CrowdNav)."""
        if not all(k in self.infos for k in CROWD_FLAGS):
            return None
        return crowd_metrics(self.infos, self.lengths)

    def info_summary(self) -> dict[str, float | None]:
        """The env's end-of-episode info over the episodes (QWOP): mean and best distance, the share that finished
        and that fell, the fastest finishing race time (None when none finished); {} where the env reports none."""
        out: dict[str, float | None] = {}
        if "distance" in self.infos:
            d = np.asarray(self.infos["distance"], dtype=float)
            out["distance_mean"], out["distance_max"] = float(d.mean()), float(d.max())
        for key in ("finished", "fell"):
            if key in self.infos:
                out[key] = float(np.mean(np.asarray(self.infos[key], dtype=bool)))
        if "finished" in self.infos and "time" in self.infos:
            done = np.asarray(self.infos["finished"], dtype=bool)
            times = np.asarray(self.infos["time"], dtype=float)[done]
            out["finish_time"] = float(times.min()) if times.size else None
        return out

    def as_dict(self) -> dict:
        r = np.asarray(self.returns)
        return {
            "mean_return": float(r.mean()),
            "std_return": float(r.std()),
            "min_return": float(r.min()),
            "max_return": float(r.max()),
            "mean_length": float(np.mean(self.lengths)),
            "mean_score": self.score_mean,
            "std_score": float(np.std(self.scores)),
            "episodes": len(self.returns),
            "seed": self.seed,
            **self.info_summary(),
            **{k: v for k, v in asdict(self).items() if k in ("returns", "lengths", "scores")},
            **({"infos": self.infos} if self.infos else {}),
            **({"crowd": crowd} if (crowd := self.crowd) is not None else {}),
        }


class Evaluator:
    """Holds a vector env for evaluation so repeated evaluations during training do not rebuild it."""

    def __init__(self, env_cfg: EnvConfig, episodes: int):
        self.episodes = episodes
        self.env_id = env_cfg.id
        self.copies = min(episodes, MAX_PARALLEL)
        self.envs: gym.vector.VectorEnv = make_vec_env(env_cfg, self.copies)
        require_next_step_autoreset(self.envs)

    def close(self) -> None:
        self.envs.close()

    def run(
        self,
        act: Callable[[np.ndarray], np.ndarray],
        seed: int,
        epsilon: float = 0.0,
        n_actions: int | None = None,
    ) -> EvalResult:
        """``act(obs[B, ...]) -> actions[B]``; with ``epsilon`` > 0 a random action replaces it that often."""
        rng = np.random.default_rng(seed)
        returns: list[float] = []
        lengths: list[int] = []
        scores: list[float] = []
        infos: dict[str, list] = {}
        round_seed = seed
        while len(returns) < self.episodes:
            need = min(self.copies, self.episodes - len(returns))
            r, n, sc, info = self._round(act, round_seed, epsilon, n_actions, rng)
            returns += r[:need].tolist()
            lengths += n[:need].tolist()
            scores += sc[:need].tolist()
            for key, values in info.items():
                infos.setdefault(key, []).extend(values[:need].tolist())
            round_seed += self.copies
        infos = {k: v for k, v in infos.items() if len(v) == len(returns)}  # only what every episode reported
        return EvalResult(returns=returns, lengths=lengths, seed=seed, scores=scores, infos=infos)

    def _round(self, act, seed, epsilon, n_actions, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """One episode in each copy: (returns, lengths, scores, the env's end-of-episode info) by copy."""
        obs, _ = self.envs.reset(seed=seed)
        k = self.copies
        stats = EpisodeStats(k, self.env_id, info_keys=INFO_KEYS)
        out = np.zeros((3, k))
        info_out: dict[str, np.ndarray] = {}
        seen: dict[str, np.ndarray] = {}
        running = np.ones(k, dtype=bool)
        while running.any():
            actions = np.asarray(act(obs))
            if epsilon > 0.0:
                explore = rng.random(k) < epsilon
                actions = np.where(explore, rng.integers(0, n_actions, size=k), actions)
            obs, reward, terminated, truncated, infos = self.envs.step(actions.astype(np.int64))
            done = terminated | truncated
            ended = stats.update(reward, done, running, next_obs=obs, terminated=terminated, infos=infos)
            out[:, ended.index] = ended.returns, ended.lengths, ended.scores
            for key, values in (ended.infos or {}).items():
                if key not in info_out:
                    info_out[key] = np.zeros(k, dtype=values.dtype)
                    seen[key] = np.zeros(k, dtype=bool)
                info_out[key][ended.index] = values
                seen[key][ended.index] = True
            running &= ~done
        kept = {key: values for key, values in info_out.items() if seen[key].all()}  # every episode reported it
        return out[0], out[1].astype(np.int64), out[2], kept


# ---------------------------------------------------------------- a trained run, loaded


class Policy:
    """A trained Q-network, ready to act: ``policy(obs[B, ...]) -> actions[B]``; ``q_values`` gives Q(s, .)."""

    def __init__(self, config: RunConfig, qnet: torch.nn.Module, n_actions: int, source: str):
        self.config = config
        self.qnet = qnet.eval()
        self.n_actions = n_actions
        self.source = source

    @torch.inference_mode()
    def q_values(self, obs: np.ndarray) -> np.ndarray:
        return self.qnet(torch.as_tensor(np.asarray(obs))).numpy()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.q_values(obs).argmax(axis=1)


def read_run_config(run_dir: Path) -> RunConfig:
    file = run_dir / "config.yaml"
    if not file.is_file():
        raise CheckpointError(f"{run_dir}: not a run folder (no config.yaml)")
    return from_yaml_text(file.read_text(), str(file))


def load_policy(run_dir: str | Path, best: bool = False) -> Policy:
    """The policy a run ended with (its newest checkpoint), or its best-evaluated weights with ``best``."""
    from dqnlab.envs import check_env
    from dqnlab.nets import build_qnet

    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    # the run's torch_threads (1 by default), as in training: torch's default (one thread per core) stalls on a
    # machine whose other cores are busy
    torch.set_num_threads(cfg.train.torch_threads)
    obs_space, n_actions = check_env(cfg.env)
    qnet = build_qnet(cfg.net, obs_space.shape, n_actions)
    if best:
        file = run_dir / "checkpoints" / "best.safetensors"
        if not file.is_file():
            raise CheckpointError(f"{run_dir}: no best weights yet (no {file.name}; the run has not evaluated)")
        tensors, source = _read_tensors(file), str(file)
    else:
        ckpt = load_latest(run_dir / "checkpoints")
        tensors, source = ckpt.weights, str(ckpt.path / "weights.safetensors")
    load_module_tensors(qnet, tensors, "online", source)
    return Policy(cfg, qnet, n_actions, source)


def evaluate_run(
    run_dir: str | Path, episodes: int = 10, seed: int | None = None, best: bool = False,
    epsilon: float | None = None,
) -> EvalResult:
    """Greedy returns of a trained run over ``episodes`` episodes (seeds distinct from training's by default)."""
    policy = load_policy(run_dir, best=best)
    cfg = policy.config
    seed = eval_seed(cfg.seed, 999) if seed is None else seed
    evaluator = Evaluator(cfg.env, episodes)
    try:
        eps = cfg.explore.eval_epsilon if epsilon is None else epsilon
        return evaluator.run(policy, seed, eps, policy.n_actions)
    finally:
        evaluator.close()


def eval_seed(run_seed: int, eval_index: int) -> int:
    """Seeds for evaluation, apart from the training seeds (run_seed + copy index)."""
    return (1_000_000 + run_seed * 100_003 + eval_index * 1_009) % (2**31 - 1)
