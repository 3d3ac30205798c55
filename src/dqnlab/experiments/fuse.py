"""Which of a grid's trials train together, as populations (``dqnlab compare --fuse auto``), and which alone.

A task is what one worker runs: one trial, or a population of trials trained in one process (their networks
stacked, see ``dqnlab.population``) into ``populations/<name>/`` in the grid folder, whose member run folders are
the trials' own ``trials/<id>/`` folders (so every reader of trial folders works on them unchanged).

The rule, for the trials still to run in an invocation's first round (``fuse="auto"``):

1. A trial that is a member still training of a population the grid folder already holds (its
   ``population.json`` says running or interrupted: an interrupted or killed invocation) goes back into that
   population, which resumes as a whole, provided every member it would train is still to run and none went on
   alone since (its newest checkpoint is the one ``population.json`` names). Otherwise the population is left,
   and its trials go on as below. Its finished members that lack ``done.json`` (a kill just after they ended)
   come along, for the population to write it.
2. A trial with a checkpoint of its own (interrupted as a plain trial, or left by its population) resumes alone,
   and so does one the stacked learner cannot take (``population.members.unstacked``: noisy or distributional
   agents) or would take slower than one trial after another (``slower_stacked``: a convolutional network on the
   CPU).
3. The other trials (not started) are grouped by ``fuse_key``: the trials that can share a population (the same
   environment, network, replay shape and the settings of the shared clock), in the grid's order. A group of more
   than ``max_members`` (64) is cut into ``ceil(n / max_members)`` parts.
4. While there are fewer tasks than workers, the group whose parts are largest is cut into one part more, until
   every worker has a task or every part is a single trial; a group's parts are consecutive trials of the grid,
   as equal in size as can be. So the ``classic`` grid (9 groups of 3 seeds) on 2 workers is 9 populations of
   3; one group of 10 seeds is 2 populations of 5 on 2 workers, 4 + 3 + 3 on 3 workers, 10 plain trials on 16.
5. A part of one trial runs as a plain trial.

Retries (the rounds after the first) and ``fuse="off"`` run every trial alone: a member that failed resumes by
itself from its checkpoint, so a trial that takes its process down cannot take other trials down with it twice.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError

FUSE_MODES = ("auto", "off")
MAX_MEMBERS = 64
POPULATIONS_DIR = "populations"  # in the grid folder: one folder per population


@dataclass
class Task:
    """What one worker runs: ``states`` (TrialState, one or more), and for a population its folder (relative
    to the grid folder) and whether it resumes one that is there."""

    states: list[Any]
    population: str | None = None
    resume: bool = False


def check_fuse(fuse: str, max_members: int = MAX_MEMBERS) -> None:
    if fuse not in FUSE_MODES:
        raise ConfigError(f"--fuse = {fuse!r}: allowed are {', '.join(repr(m) for m in FUSE_MODES)} (auto: a "
                          "grid's compatible trials train together as populations; off: every trial alone)")
    if isinstance(max_members, bool) or not isinstance(max_members, int) or max_members < 1:
        raise ConfigError(f"max_members = {max_members!r}: allowed are integers of at least 1")


def plan(grid: Any, out: Path, todo: list[Any], workers: int, fuse: str = "auto",
         max_members: int = MAX_MEMBERS) -> list[Task]:
    """The tasks that run ``todo`` (TrialState of ``grid``'s trials, in the grid folder ``out``), by the rule
    above; in the grid's order of each task's first trial."""
    check_fuse(fuse, max_members)
    if fuse == "off":
        return [Task([s]) for s in todo]
    from dqnlab.population.members import fuse_key, slower_stacked, unstacked
    from dqnlab.training import checkpoint as ckpt

    configs = {t.id: t.config for t in grid.trials}
    order = {t.id: k for k, t in enumerate(grid.trials)}
    fixed = _resumable(out, todo)
    claimed = {id(s) for task in fixed for s in task.states}
    groups: dict[str, list[Any]] = {}
    for s in todo:
        if id(s) in claimed:
            continue
        if (ckpt.has_checkpoint(out / s.run_dir / "checkpoints") or unstacked(configs[s.id]) is not None
                or slower_stacked(configs[s.id]) is not None):
            fixed.append(Task([s]))
        else:
            groups.setdefault(fuse_key(configs[s.id]), []).append(s)
    members = list(groups.values())
    parts = _parts([len(g) for g in members], max(1, workers) - len(fixed), max_members)
    taken = _taken_names(out) | {t.population for t in fixed if t.population}
    tasks = list(fixed)
    for group, n in zip(members, parts, strict=True):
        for piece in _cut(group, n):
            if len(piece) == 1:
                tasks.append(Task(piece))
            else:
                name = _free_name(_common_labels(grid, piece), taken)
                taken.add(name)
                tasks.append(Task(piece, population=name))
    return sorted(tasks, key=lambda t: min(order[s.id] for s in t.states))


def _parts(sizes: list[int], room: int, max_members: int) -> list[int]:
    """How many parts each group is cut into: at most ``max_members`` trials a part, and more parts (of the
    groups whose parts are largest) while there are fewer than ``room`` parts in all."""
    parts = [math.ceil(n / max_members) for n in sizes]
    while sum(parts) < room:
        can = [k for k, n in enumerate(sizes) if parts[k] < n]
        if not can:
            break
        k = max(can, key=lambda j: (math.ceil(sizes[j] / parts[j]), -j))
        parts[k] += 1
    return parts


def _cut(group: list[Any], n: int) -> list[list[Any]]:
    """``group`` in ``n`` consecutive parts, the first ``len % n`` of them one longer."""
    size, extra = divmod(len(group), n)
    pieces, start = [], 0
    for k in range(n):
        end = start + size + (k < extra)
        pieces.append(group[start:end])
        start = end
    return pieces


def _common_labels(grid: Any, states: list[Any]) -> str:
    """A population's name: the labels all its members share, in the order of the grid's axes ('all' if none)."""
    shared = [states[0].labels[a] for a in grid.axes if all(s.labels.get(a) == states[0].labels.get(a)
                                                             for s in states)]
    return "/".join(shared) or "all"


def _free_name(base: str, taken: set[str]) -> str:
    name, k = f"{POPULATIONS_DIR}/{base}", 1
    while name in taken:
        k += 1
        name = f"{POPULATIONS_DIR}/{base}~{k}"
    return name


def _manifests(out: Path) -> list[Path]:
    from dqnlab.population.run import MANIFEST

    root = out / POPULATIONS_DIR
    return sorted(root.rglob(MANIFEST)) if root.is_dir() else []


def _taken_names(out: Path) -> set[str]:
    """The population folders the grid folder holds (a new population never reuses one)."""
    return {p.parent.relative_to(out).as_posix() for p in _manifests(out)}


def _resumable(out: Path, todo: list[Any]) -> list[Task]:
    """Rule 1: the populations of the grid folder that are to resume, with the trials they take."""
    from dqnlab.errors import RunFolderError
    from dqnlab.experiments.trial import read_done
    from dqnlab.population.run import read_manifest
    from dqnlab.training import checkpoint as ckpt

    by_dir = {os.path.normpath(out / s.run_dir): s for s in todo}
    tasks, claimed = [], set()
    for manifest in _manifests(out):
        folder = manifest.parent
        try:
            entries = read_manifest(folder)["members"]
        except RunFolderError:
            continue
        going, ended, ok = [], [], True
        for e in entries:
            d = os.path.normpath(folder / str(e.get("dir")))
            s = by_dir.get(d)
            if e.get("status") in ("running", "interrupted"):
                steps = ckpt.available_steps(Path(d) / "checkpoints")
                ok &= s is not None and e.get("step") is not None and bool(steps) and max(steps) == e["step"]
                going.append(s)
            elif e.get("status") == "finished" and s is not None and read_done(Path(d)) is None:
                ended.append(s)
        states = [s for s in going + ended if s is not None]
        if ok and states and not claimed.intersection(map(id, states)):
            claimed.update(map(id, states))
            tasks.append(Task(states, population=folder.relative_to(out).as_posix(), resume=True))
    return tasks


def population_of(tasks: list[Task]) -> dict[str, str]:
    """Trial id -> the population folder it runs in (for ``--list``)."""
    return {s.id: t.population for t in tasks if t.population for s in t.states}
