"""The study in its database: opening the storage, making or continuing the study, putting back the trials a
killed process left running, and the workers that ask it for trials.

The storage is any SQLAlchemy URL Optuna's RDBStorage takes; by default ``sqlite:///OUT/tune.db``. A trial
records the host and process that runs it; a trial still RUNNING whose process on this host is gone (a kill -9)
is marked failed when a search starts, and the same parameters are enqueued again (the new trial's
``retry_of`` names the old one). Trials of other hosts send heartbeats; one silent for ``GRACE_S`` is failed
and enqueued again the same way, by whichever worker notices.
"""

from __future__ import annotations

import os
import socket
import time
import warnings
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError

HEARTBEAT_S = 30
GRACE_S = 120
DEFAULT_DB = "tune.db"


def _quiet() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)


def default_storage(out: Path) -> str:
    return f"sqlite:///{(out / DEFAULT_DB).resolve()}"


def shown_url(url: str) -> str:
    """The URL without its password, for files and messages."""
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - not a URL SQLAlchemy reads: shown as given
        return url


def requeue(study: Any, trial: Any) -> None:
    """A failed trial that did not end by itself (killed, silent, interrupted): its parameters again."""
    study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number}, skip_if_exists=False)


def open_storage(url: str) -> Any:
    """Optuna's RDBStorage at ``url`` (tables made if new), or a ConfigError naming the URL."""
    _quiet()
    import optuna

    try:
        with warnings.catch_warnings():  # heartbeats are marked experimental
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            # SQLite: several worker processes wait for the file's lock (30 s) rather than fail at once
            engine = {"connect_args": {"timeout": 30}} if url.startswith("sqlite") else None
            return optuna.storages.RDBStorage(url, engine_kwargs=engine, heartbeat_interval=HEARTBEAT_S,
                                              grace_period=GRACE_S, heartbeat_stale_trial_callback=requeue)
    except Exception as err:  # noqa: BLE001 - a driver missing, a server not there, a path not writable...
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(f"--storage {shown_url(url)}: cannot open it as a study database: {first} (any "
                          "SQLAlchemy URL: sqlite:///path/tune.db, postgresql://user@host/db, with its driver "
                          "installed)") from None


def make_sampler(space: Any, worker: int = 0, held: int = 0) -> Any:
    """The space's sampler; with a seed, one of its own for each worker and for each start of the search (after
    ``held`` trials), so that workers, and a continued study, do not propose the same points again."""
    import optuna

    name, seed = space.sampler.name, space.sampler.seed
    seed = None if seed is None else (seed + 7_919 * worker + 104_729 * held) % 2**32
    startup = space.sampler.startup_trials
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=10 if startup is None else startup)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if name == "gp":
        return optuna.samplers.GPSampler(seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed)
    return optuna.samplers.QMCSampler(seed=seed)


def make_pruner(space: Any) -> Any:
    import optuna

    p = space.pruner
    if p.name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=5 if p.startup_trials is None else p.startup_trials,
                                           n_warmup_steps=p.warmup_steps or 0)
    if p.name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=p.warmup_steps or "auto")
    return optuna.pruners.NopPruner()


def load_study(storage: Any, name: str, space: Any, worker: int = 0) -> Any:
    import optuna

    study = optuna.load_study(study_name=name, storage=storage, pruner=make_pruner(space))
    study.sampler = make_sampler(space, worker, len(study.get_trials(deepcopy=False)))
    return study


def create_or_resume(storage: Any, name: str, space: Any, base_fingerprint: str) -> tuple[Any, bool]:
    """The study ``name`` (made if new: its direction, space and base config recorded), and whether it was
    there before. A study made with another space or base config is a ConfigError."""
    import optuna

    existing = {s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}
    study = optuna.create_study(study_name=name, storage=storage, direction=space.objective.direction,
                                sampler=make_sampler(space), pruner=make_pruner(space), load_if_exists=True)
    attrs = study.user_attrs
    if name not in existing or "space" not in attrs:
        study.set_user_attr("space", space.fingerprint())
        study.set_user_attr("base", base_fingerprint)
        return study, False
    for key, now, what in (("space", space.fingerprint(), "search space"), ("base", base_fingerprint,
                                                                            "base config")):
        if attrs.get(key) != now:
            raise ConfigError(f"study {name!r} in this storage was made with another {what}; the same command "
                              f"continues a study, so give another --out (or --study) to start a new one")
    return study, True


def _alive(pid: Any) -> bool:
    try:
        os.kill(int(pid), 0)
    except PermissionError:
        return True
    except (TypeError, ValueError, OSError):
        return False
    return True


def recover(study: Any) -> list[int]:
    """Fail and enqueue again the RUNNING trials whose process on this host is gone; their numbers."""
    import optuna

    host = socket.gethostname()
    storage = study._storage
    done = []
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        if t.user_attrs.get("host") != host or _alive(t.user_attrs.get("pid")):
            continue
        storage.set_trial_system_attr(t._trial_id, "fail_reason", "its process is gone (killed)")
        if storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL):
            requeue(study, t)
            done.append(t.number)
    return done


def counted(trials: list[Any]) -> int:
    """The trials that count toward --trials: those started (running or ended), but the failed ones enqueued
    again (their rerun counts instead, once it starts: a worker runs the enqueued trials first)."""
    retried = {t.user_attrs.get("retry_of") for t in trials}
    return sum(1 for t in trials if t.number not in retried and t.state.name != "WAITING")


def worker(spec: dict[str, Any], on_trial: Any = None) -> dict[str, Any]:
    """One worker of a search (what a backend runs; plain data in and out): asks the study for trials until it
    holds ``trials`` of them or the deadline has passed. Returns {"worker", "ran", "interrupted"}.
    ``on_trial(frozen trial)``: after each trial (in this process only)."""
    import optuna

    from dqnlab.tune.space import parse_space
    from dqnlab.tune.trial import Context, SearchInterrupted, run_one

    _quiet()
    space = parse_space(spec["space"])
    storage = open_storage(spec["storage"])
    study = load_study(storage, spec["study"], space, spec.get("worker", 0))
    ctx = Context(space=space, base=spec["base"], out=Path(spec["out"]))
    ran, interrupted = 0, False
    current: dict[str, Any] = {}

    def objective(trial: Any) -> float:
        current["trial"] = trial
        try:
            return run_one(trial, ctx)
        except (SearchInterrupted, optuna.TrialPruned):
            raise
        except Exception as err:  # noqa: BLE001 - the trial fails, in words; the search goes on
            trial.set_user_attr("error", f"{type(err).__name__}: {err}"[:2000])
            raise

    while True:
        if counted(study.get_trials(deepcopy=False)) >= spec["trials"]:
            break
        if spec.get("deadline") is not None and time.time() >= spec["deadline"]:
            break
        try:
            study.optimize(objective, n_trials=1, catch=())
        except SearchInterrupted:
            interrupted = True
            requeue(study, current["trial"])
            break
        except KeyboardInterrupt:  # a second signal: stopped at once; the trial reruns next time
            requeue(study, current["trial"])
            raise
        except Exception:  # noqa: BLE001, S110 - a failed trial: recorded in the study (its error attribute)
            pass
        ran += 1
        if on_trial is not None and "trial" in current:
            on_trial(study._storage.get_trial(current["trial"]._trial_id))
    return {"worker": spec.get("worker", 0), "ran": ran, "interrupted": interrupted}
