"""Greedy evaluation: run K episodes in parallel copies of the environment and report their returns and scores
(study 002's score on MountainCar-v0, the return elsewhere; see ``dqnlab.envs.stats``), and the evaluation metrics
of the run's metrics families (``dqnlab.envs.metrics``), from the env's info at each episode's end: QWOP's
distance, race time, fell and finished; CrowdNav's success, collision and timeout rates, time to goal, path
length and discomfort (``crowd_metrics``)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from dqnlab.agent.masking import explore_actions, masked_argmax
from dqnlab.config import ConfigError, EnvConfig, RunConfig, from_yaml_text
from dqnlab.envs import EpisodeStats, families_for, make_vec_env, require_next_step_autoreset
from dqnlab.envs.crowdnav.metrics import ENDS, crowd_metrics
from dqnlab.envs.masks import MaskReader, probe
from dqnlab.envs.metrics import eval_info_keys, summarize
from dqnlab.population.folder import is_population, not_a_run_folder
from dqnlab.training.checkpoint import CheckpointError, _read_tensors, load_latest, load_module_tensors, load_step

MAX_PARALLEL = 16  # copies stepped together while evaluating


@dataclass
class EvalResult:
    returns: list[float]
    lengths: list[int]
    seed: int
    scores: list[float]
    infos: dict[str, list] = field(default_factory=dict)  # per episode, the end-of-episode info the env reported
    checkpoint: str | None = None  # evaluate_run: the checkpoint evaluated (its folder, or best.safetensors)
    step: int | None = None  # evaluate_run: the env step its weights were saved at
    epsilon: float | None = None  # evaluate_run: the share of random actions (0: greedy)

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
        """crowd_metrics of the episodes, where the env reported success, collision and timeout (CrowdNav): the
        ``crowd`` object of ``dqnlab eval --json`` (the same numbers as the flat evals.csv fields)."""
        if not all(k in self.infos for k in ENDS):
            return None
        return crowd_metrics(self.infos, self.lengths)

    def info_summary(self) -> dict[str, float | int | None]:
        """The evaluation metrics of the run's metrics families over the episodes (their evals.csv fields: QWOP's
        mean and best distance, shares finished and fell, fastest race time (on the game's clock and in physics
        seconds); CrowdNav's rates, time to goal, path length, discomfort); {} where the env reports none of their
        info."""
        return summarize(self.infos, self.lengths)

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
            **{k: v for k in ("checkpoint", "step", "epsilon") if (v := getattr(self, k)) is not None},
        }


class Evaluator:
    """Holds a vector env for evaluation so repeated evaluations during training do not rebuild it.

    Where the environment gives action masks (``masks``: ``dqnlab.envs.masks.probe``'s answer, or "probe" to ask
    it here), the policy is called as ``act(obs, mask)`` with the copies' legal actions (B, A) bool, and the
    ``epsilon`` random actions are drawn among the legal ones; otherwise as ``act(obs)``."""

    def __init__(self, env_cfg: EnvConfig, episodes: int, masks: str | None = "probe"):
        self.episodes = episodes
        self.families = families_for(env_cfg)
        self.copies = min(episodes, MAX_PARALLEL)
        self.info_keys = eval_info_keys(self.families)
        self.envs: gym.vector.VectorEnv = make_vec_env(env_cfg, self.copies)
        require_next_step_autoreset(self.envs)
        source = probe(env_cfg, self.envs) if masks == "probe" else masks
        self.masks = None if source is None else MaskReader(self.envs, source,
                                                            self.envs.single_action_space.n)

    def close(self) -> None:
        self.envs.close()

    def run(
        self,
        act: Callable[[np.ndarray], np.ndarray],
        seed: int,
        epsilon: float = 0.0,
        n_actions: int | None = None,
        after_step: Callable[[gym.vector.VectorEnv, np.ndarray, np.ndarray], None] | None = None,
    ) -> EvalResult:
        """``act(obs[B, ...]) -> actions[B]``; with ``epsilon`` > 0 a random action replaces it that often.
        ``after_step(envs, episodes, stepped)``, if given, is called after each vector step: ``episodes`` (copies,)
        the index of the episode each copy plays (this evaluation's count; indices >= ``episodes`` are the last
        round's surplus, dropped), ``stepped`` (copies,) bool the copies whose episode that step was part of (so a
        caller can read the env's state at an episode's end before the next step resets it)."""
        evaluation = _Evaluation(self, seed, epsilon, n_actions)
        while (round_ := evaluation.next_round()) is not None:
            index = len(evaluation.returns) + np.arange(self.copies)
            while round_.running.any():
                stepped = round_.running.copy()
                round_.step(act(round_.obs) if round_.mask is None else act(round_.obs, round_.mask))
                if after_step is not None:
                    after_step(self.envs, index, stepped)
            evaluation.add(round_)
        return evaluation.result()


class _Round:
    """One episode in each of an evaluator's copies, stepped one vector step at a time (by ``Evaluator.run`` and
    ``evaluate_many`` alike): ``obs`` the copies' observations, ``running`` which copies' episodes go on."""

    def __init__(self, evaluator: Evaluator, seed: int, epsilon: float, n_actions: int | None,
                 rng: np.random.Generator):
        self.envs, self.epsilon, self.n_actions, self.rng = evaluator.envs, epsilon, n_actions, rng
        self.masks = evaluator.masks
        self.obs, infos = self.envs.reset(seed=seed)
        self.mask = None if self.masks is None else self.masks.read(infos)  # (copies, A): legal actions of obs
        k = self.k = evaluator.copies
        self.stats = EpisodeStats(k, evaluator.families, info_keys=evaluator.info_keys)
        self.out = np.zeros((3, k))
        self.info_out: dict[str, np.ndarray] = {}
        self.seen: dict[str, np.ndarray] = {}
        self.running = np.ones(k, dtype=bool)

    def step(self, actions) -> None:
        """One vector step with the policy's ``actions[copies]`` (epsilon-greedy from this round's generator)."""
        actions = np.asarray(actions)
        k = self.k
        if self.epsilon > 0.0:
            explore = self.rng.random(k) < self.epsilon
            actions = np.where(explore, explore_actions(self.rng, k, self.n_actions, self.mask), actions)
        self.obs, reward, terminated, truncated, infos = self.envs.step(actions.astype(np.int64))
        if self.masks is not None:
            self.mask = self.masks.read(infos, terminated)
        done = terminated | truncated
        ended = self.stats.update(reward, done, self.running, next_obs=self.obs, terminated=terminated,
                                  infos=infos)
        self.out[:, ended.index] = ended.returns, ended.lengths, ended.scores
        for key, values in (ended.infos or {}).items():
            if key not in self.info_out:
                self.info_out[key] = np.zeros(k, dtype=values.dtype)
                self.seen[key] = np.zeros(k, dtype=bool)
            self.info_out[key][ended.index] = values
            self.seen[key][ended.index] = True
        self.running &= ~done

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """(returns, lengths, scores, the env's end-of-episode info) by copy."""
        kept = {key: values for key, values in self.info_out.items() if self.seen[key].all()}  # every episode
        return self.out[0], self.out[1].astype(np.int64), self.out[2], kept


class _Evaluation:
    """One evaluation's episodes, gathered round by round (``copies`` episodes a round, the last round's
    surplus dropped) into its EvalResult; the epsilon draws come from ``default_rng(seed)``."""

    def __init__(self, evaluator: Evaluator, seed: int, epsilon: float, n_actions: int | None):
        self.evaluator, self.seed, self.epsilon, self.n_actions = evaluator, seed, epsilon, n_actions
        self.rng = np.random.default_rng(seed)
        self.round_seed = seed
        self.returns: list[float] = []
        self.lengths: list[int] = []
        self.scores: list[float] = []
        self.infos: dict[str, list] = {}

    def next_round(self) -> _Round | None:
        """The next round, reset with its seed; None once ``episodes`` episodes ended."""
        if len(self.returns) >= self.evaluator.episodes:
            return None
        return _Round(self.evaluator, self.round_seed, self.epsilon, self.n_actions, self.rng)

    def add(self, round_: _Round) -> None:
        need = min(self.evaluator.copies, self.evaluator.episodes - len(self.returns))
        r, n, sc, info = round_.result()
        self.returns += r[:need].tolist()
        self.lengths += n[:need].tolist()
        self.scores += sc[:need].tolist()
        for key, values in info.items():
            self.infos.setdefault(key, []).extend(values[:need].tolist())
        self.round_seed += self.evaluator.copies

    def result(self) -> EvalResult:
        infos = {k: v for k, v in self.infos.items() if len(v) == len(self.returns)}  # what every episode reported
        return EvalResult(returns=self.returns, lengths=self.lengths, seed=self.seed, scores=self.scores,
                          infos=infos)


def evaluate_many(evaluators: list[Evaluator], act: Callable[[np.ndarray], np.ndarray], seeds: list[int],
                  epsilons: list[float], n_actions: int) -> list[EvalResult]:
    """M members' evaluations at once: ``evaluators[m]`` (its own vector env; all M with the same copies, episodes
    and observation shape) with member m's policy. ``act(obs[M, copies, *obs_shape]) -> actions[M, copies]`` is
    called once per step for all members together (a population's stacked network); a member whose copies have
    all ended passes its last observations, its actions are ignored and its env is not stepped. The rounds run in
    lockstep. Result m equals ``evaluators[m].run(act_m, seeds[m], epsilons[m], n_actions)`` exactly: the same
    returns, lengths, scores and infos, from the same draws of member m's generator ``default_rng(seeds[m])``.
    Where the environment gives action masks, ``act(obs, mask[M, copies, A])`` gets the legal actions too."""
    m_count = len(evaluators)
    if len(seeds) != m_count or len(epsilons) != m_count:
        raise ValueError(f"evaluate_many: {m_count} evaluators but {len(seeds)} seeds and {len(epsilons)} "
                         "epsilons; give one seed and one epsilon per evaluator")
    if not evaluators:
        return []
    first = evaluators[0]
    shape = first.envs.single_observation_space.shape
    for m, e in enumerate(evaluators):
        got = (e.copies, e.episodes, e.envs.single_observation_space.shape)
        if got != (first.copies, first.episodes, shape):
            raise ValueError(f"evaluate_many: evaluators[{m}] has copies={e.copies}, episodes={e.episodes}, "
                             f"observation shape {got[2]}; allowed is what evaluators[0] has: copies="
                             f"{first.copies}, episodes={first.episodes}, observation shape {shape}")
    evaluations = [_Evaluation(e, s, eps, n_actions) for e, s, eps in zip(evaluators, seeds, epsilons, strict=True)]
    while (rounds := [ev.next_round() for ev in evaluations])[0] is not None:
        obs = np.empty((m_count, first.copies, *rounds[0].obs.shape[1:]), dtype=rounds[0].obs.dtype)
        masked = rounds[0].mask is not None
        mask = np.ones((m_count, first.copies, n_actions), dtype=bool) if masked else None
        for m, round_ in enumerate(rounds):
            obs[m] = round_.obs
            if masked:
                mask[m] = round_.mask
        live = list(range(m_count))
        while live:
            actions = np.asarray(act(obs) if mask is None else act(obs, mask))
            if actions.shape[:2] != (m_count, first.copies):
                raise ValueError(f"evaluate_many: act returned actions of shape {actions.shape}; allowed is "
                                 f"[members, copies] = ({m_count}, {first.copies})")
            for m in live:
                rounds[m].step(actions[m])
                obs[m] = rounds[m].obs
                if mask is not None:
                    mask[m] = rounds[m].mask
            live = [m for m in live if rounds[m].running.any()]
        for evaluation, round_ in zip(evaluations, rounds, strict=True):
            evaluation.add(round_)
    return [evaluation.result() for evaluation in evaluations]


# ---------------------------------------------------------------- a trained run, loaded


class Policy:
    """A trained Q-network, ready to act: ``policy(obs)`` -> the greedy action(s); ``q_values`` gives Q(s, .).
    ``obs`` is one observation (of the env's observation shape: an int action, (A,) Q-values) or a batch
    obs[B, ...] (actions[B], Q[B, A])."""

    def __init__(self, config: RunConfig, qnet: torch.nn.Module, n_actions: int, source: str,
                 checkpoint: str | None = None, step: int | None = None,
                 obs_shape: tuple[int, ...] | None = None):
        self.config = config
        self.qnet = qnet.eval()
        self.n_actions = n_actions
        self.source = source  # the weights file
        self.checkpoint = checkpoint or source  # the checkpoint folder (or best.safetensors)
        self.step = step  # the env step the weights were saved at
        self.obs_shape = None if obs_shape is None else tuple(obs_shape)

    def _single(self, obs: np.ndarray) -> bool:
        return self.obs_shape is not None and obs.shape == self.obs_shape

    @torch.inference_mode()
    def q_values(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if self._single(obs):
            return self.qnet(torch.as_tensor(obs[None])).numpy()[0]
        return self.qnet(torch.as_tensor(obs)).numpy()

    def __call__(self, obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray | int:
        """The greedy action(s); with ``mask`` ((A,) or (B, A) bool, True where legal) among legal ones."""
        q = self.q_values(obs)
        best = masked_argmax(q, None if mask is None else np.asarray(mask, dtype=bool))
        return int(best) if q.ndim == 1 else best


def read_run_config(run_dir: Path) -> RunConfig:
    file = run_dir / "config.yaml"
    if not file.is_file():
        if is_population(run_dir):
            raise CheckpointError(not_a_run_folder(run_dir))
        raise CheckpointError(f"{run_dir}: not a run folder (no config.yaml)")
    return from_yaml_text(file.read_text(), str(file))


def which_checkpoint(checkpoint: str | int | None = None, best: bool = False) -> str | int:
    """``--checkpoint STEP|best|last`` (``--best``: best) as "best", "last" or a step; ConfigError otherwise."""
    if checkpoint is None:
        return "best" if best else "last"
    text = str(checkpoint).strip().lower()
    which: str | int
    if text in ("best", "last"):
        which = text
    else:
        try:
            which = int(text)
        except ValueError:
            raise ConfigError(f"--checkpoint = {checkpoint!r}: allowed are an env step (an integer), best or "
                              "last") from None
        if which < 0:
            raise ConfigError(f"--checkpoint = {checkpoint!r}: an env step is >= 0")
    if best and which != "best":
        raise ConfigError(f"--best and --checkpoint {checkpoint} ask for two checkpoints; give one")
    return which


def load_policy(run_dir: str | Path, best: bool = False, checkpoint: str | int | None = None) -> Policy:
    """The policy a run ended with (its newest checkpoint), or its best-evaluated weights with ``best``, or
    ``checkpoint``: "last", "best" or the env step of a checkpoint kept."""
    from dqnlab.envs import check_env
    from dqnlab.nets import build_qnet

    which = which_checkpoint(checkpoint, best)
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    # the run's torch_threads (1 by default), as in training: torch's default (one thread per core) stalls on a
    # machine whose other cores are busy
    torch.set_num_threads(cfg.train.torch_threads)
    obs_space, n_actions = check_env(cfg.env)
    qnet = build_qnet(cfg.net, obs_space.shape, n_actions, cfg.agent)
    if which == "best":
        file = run_dir / "checkpoints" / "best.safetensors"
        if not file.is_file():
            raise CheckpointError(f"{run_dir}: no best weights yet (no {file.name}; the run has not evaluated)")
        tensors, source = _read_tensors(file), str(file)
        folder, step = source, _best_step(file.with_suffix(".json"))
    else:
        ckpt = load_latest(run_dir / "checkpoints") if which == "last" else load_step(run_dir / "checkpoints", which)
        tensors, source = ckpt.weights, str(ckpt.path / "weights.safetensors")
        folder, step = str(ckpt.path), ckpt.step
    load_module_tensors(qnet, tensors, "online", source)
    return Policy(cfg, qnet, n_actions, source, checkpoint=folder, step=step, obs_shape=obs_space.shape)


def _best_step(file: Path) -> int | None:
    """The env step best.json says the best weights were saved at (None if it cannot be read)."""
    try:
        step = json.loads(file.read_text())["step"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return step if isinstance(step, int) else None


def evaluate_run(
    run_dir: str | Path, episodes: int = 10, seed: int | None = None, best: bool = False,
    epsilon: float | None = None, checkpoint: str | int | None = None,
    after_step: Callable[[gym.vector.VectorEnv, np.ndarray, np.ndarray], None] | None = None,
) -> EvalResult:
    """Returns of a trained run over ``episodes`` episodes (seeds distinct from training's by default), acting
    as in its evaluations: greedy, or with ``explore.eval_epsilon`` random actions (``epsilon`` overrides it).
    ``checkpoint``: "last" (default), "best" (also ``best``) or the env step of a checkpoint kept. The result
    names the checkpoint, its env step and the epsilon used. ``after_step``: see ``Evaluator.run``."""
    if epsilon is not None and not 0.0 <= epsilon <= 1.0:
        raise ConfigError(f"--epsilon = {epsilon}: must be in [0, 1] (0: greedy)")
    policy = load_policy(run_dir, best=best, checkpoint=checkpoint)
    cfg = policy.config
    seed = eval_seed(cfg.seed, 999) if seed is None else seed
    evaluator = Evaluator(cfg.env, episodes)
    try:
        eps = cfg.explore.eval_epsilon if epsilon is None else epsilon
        result = evaluator.run(policy, seed, eps, policy.n_actions, after_step)
    finally:
        evaluator.close()
    result.checkpoint, result.step, result.epsilon = policy.checkpoint, policy.step, float(eps)
    return result


def eval_seed(run_seed: int, eval_index: int) -> int:
    """Seeds for evaluation, apart from the training seeds (run_seed + copy index)."""
    return (1_000_000 + run_seed * 100_003 + eval_index * 1_009) % (2**31 - 1)
