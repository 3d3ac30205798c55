"""``dqnlab tune``: a hyperparameter search on Optuna, its study in a database, its trials ordinary run folders.

``prepare`` checks everything a search needs before any trial runs (the base config, the space against it,
the storage) and makes or continues the study; ``search`` then runs its workers, in this process (one local
worker) or as tasks of an ``experiments.backends`` backend (local processes or Ray), each an Optuna worker on
the shared storage, and writes the outputs (``outputs.write_outputs``).

The tune folder::

    tune.db       the study (SQLite, unless --storage names another database)
    tune.json     what the search is: base, space, study, storage (its password left out), direction
    trials/NNNN/  trial NNNN's run folder (a population folder for several seeds that stack)
    trials.csv    a row per trial: state, value, params, env steps spent and not spent, folder
    best.yaml     the best trial's config as a preset: extends the base, with the best params
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError, is_file_source, load_raw, validate
from dqnlab.io import atomic_write_json
from dqnlab.tune.space import Space, check_space, read_space_file
from dqnlab.tune.study import counted, create_or_resume, default_storage, open_storage, recover, shown_url, worker

FORMAT = 1
MANIFEST = "tune.json"


@dataclass
class Search:
    """A search made ready by ``prepare``: nothing has run yet."""

    base_source: str
    overrides: list[str]
    space: Space
    space_data: dict[str, Any]
    base: dict[str, Any]  # the base config's data with the budget
    out: Path
    storage_url: str
    study_name: str
    study: Any
    resumed: bool
    recovered: list[int] = field(default_factory=list)


@dataclass
class SearchResult:
    search: Search
    wall_s: float
    interrupted: bool
    outputs: dict[str, Any]


def prepare(base_source: str, space_path: str | Path, out: Path, *, overrides: list[str] | None = None,
            storage: str | None = None, study_name: str | None = None, seed: int | None = None) -> Search:
    """Check the base config, the space and the storage, and make (or continue) the study. ConfigError in
    words for any mistake, before a trial runs."""
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise ConfigError("dqnlab tune needs Optuna: pip install 'dqnlab[tune]'") from None
    from dqnlab.config import apply_overrides
    from dqnlab.envs import check_env_id

    data = apply_overrides(load_raw(base_source), overrides or [])
    if seed is not None:
        data["seed"] = seed
    cfg = validate(data)
    check_env_id(cfg.env.id)
    space_data, space = read_space_file(space_path)
    budgeted = check_space(space, cfg.model_dump(mode="json"), str(space_path))
    base = budgeted.model_dump(mode="json")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if (out / "config.yaml").exists() or (out / "grid.json").exists():
        raise ConfigError(f"--out {out}: a run or grid folder; pick a folder of its own for the search")
    url = storage or default_storage(out)
    name = study_name or out.resolve().name
    store = open_storage(url)
    import json

    study, resumed = create_or_resume(store, name, space, json.dumps(base, sort_keys=True))
    search = Search(base_source=str(base_source), overrides=list(overrides or []), space=space,
                    space_data=space_data, base=base, out=out, storage_url=url, study_name=name, study=study,
                    resumed=resumed)
    search.recovered = recover(study)
    write_manifest(search)
    return search


def write_manifest(search: Search) -> None:
    atomic_write_json(search.out / MANIFEST, {
        "format": FORMAT, "study": search.study_name, "storage": shown_url(search.storage_url),
        "default_storage": search.storage_url == default_storage(search.out),
        "base": search.base_source, "base_is_file": is_file_source(search.base_source),
        "overrides": search.overrides, "space": search.space.model_dump(mode="json"),
        "direction": search.space.objective.direction, "metric": search.space.objective.metric,
        "seeds": search.space.budget.seeds, "total_steps": search.space.budget.total_steps,
    })


def search(s: Search, trials: int, *, workers: int = 1, backend: str = "local", address: str | None = None,
           timeout_s: float | None = None, tick: Any = None, on_trial: Any = None) -> SearchResult:
    """Run the study until it holds ``trials`` trials (those it had count) or ``timeout_s`` has passed (no
    trial starts after it), on ``workers`` workers; then write the outputs. ``tick()``: every few seconds while
    worker processes run; ``on_trial(frozen trial)``: after each trial of a worker in this process."""
    from dqnlab.tune.outputs import write_outputs

    t0 = time.perf_counter()
    deadline = None if timeout_s is None else time.time() + timeout_s
    spec = {"space": s.space_data, "storage": s.storage_url, "study": s.study_name, "base": s.base,
            "out": str(s.out.resolve()), "trials": trials, "deadline": deadline}
    interrupted = False
    try:
        if backend == "local" and workers == 1:
            interrupted = worker({**spec, "worker": 0}, on_trial)["interrupted"]
        else:
            from dqnlab.experiments.backends import make_backend

            pool = make_backend(backend, workers, address)
            for _, outcome in pool.map(worker, [{**spec, "worker": k} for k in range(workers)],
                                       tick=tick, tick_s=2.0):
                if not outcome.ok:
                    interrupted = interrupted or outcome.interrupted
                    if not outcome.interrupted and not pool.stop_requested:
                        raise ConfigError(f"a search worker failed: {outcome.error.splitlines()[0]}")
                else:
                    interrupted = interrupted or outcome.value["interrupted"]
            interrupted = interrupted or pool.stop_requested
    finally:
        outputs = write_outputs(s)
    return SearchResult(s, round(time.perf_counter() - t0, 3), interrupted, outputs)


def progress_counts(s: Search) -> dict[str, int]:
    """The study's trials by state (for a progress line), and how many count toward --trials."""
    trials = s.study.get_trials(deepcopy=False)
    counts: dict[str, int] = {}
    for t in trials:
        counts[t.state.name.lower()] = counts.get(t.state.name.lower(), 0) + 1
    counts["counted"] = counted(trials)
    return counts
