"""The run's records: metrics.csv (a row per training episode), evals.csv (a row per evaluation), values.csv
(study 000's predicted and actual returns), TensorBoard, and summary.json. The CSV columns are declared in
``log.py``; this module only fills them.

    summary.json   status, env_steps, episodes, gradient_steps, wall_s, train_wall_s, steps_per_s,
                   final_eval_mean / final_eval_score / final_eval_min / final_eval_step (the last evaluation's
                   mean return, mean score, worst return), best_eval_mean / best_eval_score / best_eval_step
                   (the return and score of the best evaluation by train.stop_metric), solved_at_step,
                   solved_at_train_s, stop_metric, stop_reason, resumes, dqnlab_version
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dqnlab._version import __version__
from dqnlab.config import RunConfig
from dqnlab.envs.metrics import evals_columns, metrics_columns
from dqnlab.io import atomic_write_json
from dqnlab.replay.nstep import discounted_sums
from dqnlab.training.log import VALUES_COLUMNS, CsvLog, truncate_csv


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


class Records:
    """The open CSV files (and TensorBoard) of a run while its loop runs."""

    def __init__(self, run_dir: Path, cfg: RunConfig, num_envs: int, resumed: bool):
        self.metrics = CsvLog(run_dir / "metrics.csv", metrics_columns(cfg.env))
        self.evals = CsvLog(run_dir / "evals.csv", evals_columns(cfg.env))
        self.tb = None
        if cfg.train.tensorboard:
            from dqnlab.training.tensorboard import TensorBoardLog

            self.tb = TensorBoardLog(run_dir)
        self.values = ValueRecorder(run_dir / "values.csv", num_envs, cfg.agent.gamma, skip_in_flight=resumed) \
            if cfg.train.record_values else None

    def episode(self, row: dict[str, Any]) -> None:
        self.metrics.write(row)
        if self.tb is not None:
            self.tb.episode(row)

    def evaluation(self, row: dict[str, Any]) -> None:
        self.evals.write(row)
        if self.tb is not None:
            self.tb.evaluation(row)

    def close(self) -> None:
        self.metrics.close()
        self.evals.close()
        if self.tb is not None:
            self.tb.close()
        if self.values is not None:
            self.values.close()


def eval_row(step: int, result: Any, train_wall_s: float) -> dict[str, Any]:
    """An evals.csv row from an EvalResult."""
    r = np.asarray(result.returns)
    return {"step": step, "mean": result.mean, "std": float(r.std()), "min": float(r.min()), "max": float(r.max()),
            "episodes": len(r), "train_wall_s": round(train_wall_s, 3), "score_mean": result.score_mean,
            "score_std": float(np.std(result.scores)), **result.info_summary()}


def truncate_to_checkpoint(run_dir: Path, cfg: RunConfig, episodes: int, step: int) -> None:
    """On resume: drop the rows written after the checkpoint, so the lost stretch does not appear twice."""
    truncate_csv(run_dir / "metrics.csv", metrics_columns(cfg.env), lambda r: int(r["episode"]) <= episodes)
    truncate_csv(run_dir / "evals.csv", evals_columns(cfg.env), lambda r: int(r["step"]) <= step)
    if (run_dir / "values.csv").exists():
        truncate_csv(run_dir / "values.csv", VALUES_COLUMNS, lambda r: int(r["episode"]) <= episodes)


def write_summary(run_dir: Path, cfg: RunConfig, c: Any, gradient_steps: int, status: str) -> dict[str, Any]:
    """summary.json from the run's Counters ``c``; returns what it wrote."""
    summary = {
        "status": status,
        "name": cfg.name,
        "env_id": cfg.env.id,
        "seed": cfg.seed,
        "env_steps": c.env_steps,
        "episodes": c.episodes,
        "gradient_steps": gradient_steps,
        "wall_s": round(c.wall_s, 3),
        "train_wall_s": round(c.train_wall_s, 3),
        "steps_per_s": round(c.env_steps / c.train_wall_s, 1) if c.train_wall_s > 0 else None,
        "final_eval_mean": c.last_eval_mean,
        "final_eval_score": c.last_eval_score,
        "final_eval_min": c.last_eval_min,
        "final_eval_step": c.last_eval_step,
        "best_eval_mean": c.best_eval_mean,
        "best_eval_score": c.best_eval_score,
        "best_eval_step": c.best_eval_step,
        "solved_at_step": c.solved_at_step,
        "solved_at_train_s": c.solved_at_train_s,
        "stop_metric": cfg.train.stop_metric,
        "stop_reason": c.stop_reason,
        "resumes": c.resumes,
        "dqnlab_version": __version__,
    }
    atomic_write_json(run_dir / "summary.json", summary)
    return summary
