"""``dqnlab eval`` on a population folder: every member evaluated as ``dqnlab eval <member folder>`` would (the
same checkpoint, seeds and epsilon, so the same numbers), then pooled: the mean and the IQM of the members' mean
returns, with the IQM's bootstrap interval."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError
from dqnlab.errors import RunFolderError
from dqnlab.population.folder import members as read_members
from dqnlab.training.checkpoint import CheckpointError
from dqnlab.training.evaluate import EvalResult, evaluate_run, which_checkpoint


@dataclass
class PopulationEval:
    run_dir: Path
    members: list[dict[str, Any]]  # per member: member (its folder as population.json names it), dir, run_seed
    # (the member's training seed), and EvalResult.as_dict()'s fields, or error where it could not be evaluated
    pooled: dict[str, Any]  # report.stats.summarize of the members' mean returns, and members / evaluated counts
    results: list[EvalResult | None] = field(default_factory=list)  # by member; None where not evaluated

    def as_dict(self) -> dict[str, Any]:
        return {"population": str(self.run_dir), "members": self.members, "pooled": self.pooled}


def evaluate_population(folder: str | Path, episodes: int = 10, seed: int | None = None, best: bool = False,
                        epsilon: float | None = None, checkpoint: str | int | None = None) -> PopulationEval:
    """Each member of the population in ``folder`` evaluated with ``evaluate_run`` (the same arguments; ``seed``
    None: each member's own evaluation seeds), and the pooled mean and IQM of their mean returns. A member that
    cannot be evaluated (no checkpoint yet) is reported with its error; none at all is a CheckpointError."""
    from dqnlab.report.stats import summarize

    which_checkpoint(checkpoint, best)  # a wrong --checkpoint is told once, not once per member
    if epsilon is not None and not 0.0 <= epsilon <= 1.0:
        raise ConfigError(f"--epsilon = {epsilon}: must be in [0, 1] (0: greedy)")
    folder = Path(folder)
    rows: list[dict[str, Any]] = []
    results: list[EvalResult | None] = []
    for m in read_members(folder):
        row: dict[str, Any] = {"member": m.name, "dir": str(m.path), "run_seed": m.seed}
        try:
            result = evaluate_run(m.path, episodes=episodes, seed=seed, best=best, epsilon=epsilon,
                                  checkpoint=checkpoint)
        except (CheckpointError, RunFolderError) as err:
            rows.append({**row, "error": str(err)})
            results.append(None)
            continue
        rows.append({**row, **result.as_dict()})
        results.append(result)
    means = [r.mean for r in results if r is not None]
    if not means:
        errors = "; ".join(f"{r['member']}: {r['error']}" for r in rows[:3])
        raise CheckpointError(f"{folder}: no member of the population could be evaluated ({errors or 'no members'})")
    pooled = {"members": len(rows), "evaluated": len(means), "mean_return": summarize(means)}
    return PopulationEval(folder, rows, pooled, results)


__all__ = ["PopulationEval", "evaluate_population"]
