"""The entry points: ``train_population`` trains K configs in one process, ``resume_population`` continues one.

A population folder:

    population.json   the members (folder, seed, status, the env step of the checkpoint that belongs to the
                      population's last checkpoint), the shared clock, and when it ended the pooled summary
    <member>/         one ordinary run folder per member (``seed_<s>`` for ``--seeds``): config.yaml, metrics.csv,
                      evals.csv, summary.json, checkpoints/, so eval, record, report and resume work on each

``dqnlab resume <population folder>`` resumes the members still training together, exactly; ``dqnlab resume
<member folder>`` continues one member alone, as a single run.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from dqnlab.config import ConfigError, RunConfig
from dqnlab.errors import RunFolderError
from dqnlab.io import atomic_write_json
from dqnlab.lock import locked
from dqnlab.population.folder import FORMAT, MANIFEST, is_population, read_manifest
from dqnlab.population.folder import pooled as _pooled
from dqnlab.population.folder import read_summary as _read_summary
from dqnlab.population.members import check_members
from dqnlab.training import checkpoint as ckpt
from dqnlab.training import state
from dqnlab.training.evaluate import read_run_config
from dqnlab.training.log import Progress


def _stacked_agent(agents: list[Any]) -> Any:
    from dqnlab.population.stacked import PopulationAgent

    return PopulationAgent(agents)


AGENT = [_stacked_agent]  # what stacks the members' agents (tests put a reference implementation here)


@dataclass
class PopulationResult:
    run_dir: Path
    members: list[dict[str, Any]]  # per member: dir, seed, status, summary (summary.json), error
    pooled: dict[str, Any]  # pooled_summary of the members
    note: str | None = None


def member_dirs(folder: Path, cfgs: list[RunConfig]) -> list[Path]:
    """seed_<s> when the members differ only in their seeds, else m<k>_seed_<s>."""
    names = [f"seed_{c.seed}" for c in cfgs]
    if len(set(names)) != len(names):
        names = [f"m{k}_seed_{c.seed}" for k, c in enumerate(cfgs)]
    return [folder / n for n in names]


def train_population(cfgs: list[RunConfig], out_dir: str | Path, *, dirs: list[str | Path] | None = None,
                     progress: bool = True, overwrite: bool = False, pause_at: int | None = None,
                     on_eval: Any = None) -> PopulationResult:
    """Train ``cfgs`` as one population into ``out_dir``: population.json there, and the member run folders
    ``dirs`` (relative to ``out_dir``, or absolute; by default ``seed_<s>`` under it).
    ``pause_at``: stop once the shared clock reaches it, checkpointed, for ``resume_population``.
    ``on_eval``: see ``training.loop.loop``; called with the population's clock and the members' means."""
    from dqnlab.training.run import check_config, prepare_folder

    check_members(cfgs)
    check_config(cfgs[0])
    folder = Path(out_dir)
    dirs = [folder / d for d in dirs] if dirs is not None else member_dirs(folder, cfgs)
    if len(set(map(os.path.abspath, dirs))) != len(dirs) or len(dirs) != len(cfgs):
        raise ConfigError(f"population: {len(cfgs)} members need {len(cfgs)} different folders, "
                          f"got {[str(d) for d in dirs]}")
    with contextlib.ExitStack() as locks:
        locks.enter_context(locked(folder, "population folder"))
        if (folder / "config.yaml").exists() or (folder / "grid.json").exists():
            raise RunFolderError(f"{folder} is a run or grid folder, not a population's; pick another --out")
        if (folder / MANIFEST).exists() and not overwrite:
            raise RunFolderError(f"{folder} already holds a population; continue it with `dqnlab resume {folder}`, "
                                 "or pass --overwrite to replace it")
        for d in dirs:
            locks.enter_context(locked(d))
            prepare_folder(d, overwrite)
        members, shared = _assemble(cfgs, dirs)
        return _train(folder, members, shared, _fresh_clock(cfgs[0]), progress, pause_at, on_eval=on_eval)


def resume_population(folder: str | Path, *, progress: bool = True, pause_at: int | None = None
                      ) -> PopulationResult:
    """Continue the members of a population still training, from the checkpoints population.json names."""
    from dqnlab.population.loop import Clock
    from dqnlab.training.records import truncate_to_checkpoint

    folder = Path(folder)
    manifest = read_manifest(folder)
    with contextlib.ExitStack() as locks:
        locks.enter_context(locked(folder, "population folder"))
        manifest = read_manifest(folder)
        entries = manifest["members"]
        dirs = [Path(os.path.normpath(folder / e["dir"])) for e in entries]
        for d in dirs:
            locks.enter_context(locked(d))
        cfgs = [read_run_config(d) for d in dirs]
        statuses = ["running" if e["status"] in ("running", "interrupted") else e["status"] for e in entries]
        if "running" not in statuses:
            return PopulationResult(folder, [{"dir": str(d), "seed": e["seed"], "status": e["status"],
                                              "summary": _read_summary(d)} for d, e in zip(dirs, entries, strict=True)],
                                    manifest.get("pooled", {}), note="every member has ended; nothing to resume")
        members, shared = _assemble(cfgs, dirs, statuses)
        for m in members:
            if m.status != "running":
                m.summary, m.saved_step = _read_summary(m.parts.run_dir), entries[m.index].get("step")
        going = [m for m in members if m.status == "running"]
        notes = []
        for m, e in ((m, entries[m.index]) for m in going):
            d = m.parts.run_dir
            try:
                checkpoint = ckpt.load_step(d / "checkpoints", int(e["step"]))
            except (ckpt.CheckpointError, KeyError, TypeError, ValueError):
                checkpoint = ckpt.load_latest(d / "checkpoints")
                notes.append(f"{d.name}: the population's checkpoint is gone; resumed from {checkpoint.path}, "
                             "not exactly in step with the others")
            m.parts.restored = state.restore(m.parts, checkpoint)
            truncate_to_checkpoint(d, m.parts.cfg, m.parts.c.episodes, checkpoint.step)
        clock = Clock(**manifest["clock"])
        if any(m.parts.c.learn_resume_at > m.parts.c.env_steps for m in going):  # a replay was not saved
            clock.learn_resume_at = clock.steps + going[0].parts.cfg.train.learning_starts
        return _train(folder, members, shared, clock, progress, pause_at, note="; ".join(notes) or None)


def _fresh_clock(cfg: RunConfig) -> Any:
    from dqnlab.population.loop import Clock

    return Clock(next_eval_at=cfg.train.eval_every)


def _assemble(cfgs: list[RunConfig], dirs: list[Path], statuses: list[str] | None = None) -> tuple[list, Any]:
    """The members' parts, and their replays' shared arrays (None where a replay is prioritized or keeps
    frames: those are sampled member by member). Made before any checkpoint is loaded into them."""
    from dqnlab.population.loop import Member
    from dqnlab.population.replay import SharedReplays
    from dqnlab.replay import UniformReplay
    from dqnlab.training.parts import assemble

    members = [Member(parts=assemble(cfg, d, progress=False), index=k,
                      status="running" if statuses is None else statuses[k])
               for k, (cfg, d) in enumerate(zip(cfgs, dirs, strict=True))]
    replays = [m.parts.replay for m in members]
    plain = all(type(r) is UniformReplay and r.frames is None for r in replays)
    return members, (SharedReplays(replays) if plain else None)


def _train(folder: Path, members: list[Any], shared: Any, clock: Any, progress: bool, pause_at: int | None,
           note: str | None = None, on_eval: Any = None) -> PopulationResult:
    from dqnlab.population.loop import PopulationLoop
    from dqnlab.training.evaluate import evaluate_many

    going = [m for m in members if m.status == "running"]
    agent = AGENT[0]([m.parts.agent for m in going])
    for j, m in enumerate(going):
        if m.parts.c.env_steps > 0:  # restored from a checkpoint: its optimizer state too
            agent.import_member(j, m.parts.agent)
        m.saved_step = m.parts.c.env_steps
    bar = Progress(max(m.parts.cfg.train.total_steps for m in members), enabled=progress)
    if note:
        bar.message(f"note: {note}")

    def write_manifest(all_members: list[Any], saved_clock: Any) -> None:
        _write_manifest(folder, all_members, saved_clock)

    runner = PopulationLoop(members, agent, shared, clock, bar, write_manifest, evaluate_many, on_eval)
    runner.run(pause_at)
    return _result(folder, members, _write_manifest(folder, members, runner.saved_clock), note=note)


def _write_manifest(folder: Path, members: list[Any], clock: Any) -> dict[str, Any]:
    entries = []
    for m in members:
        entries.append({"dir": os.path.relpath(m.parts.run_dir, folder), "seed": m.parts.cfg.seed,
                        "status": m.status,
                        "step": m.saved_step,
                        **({"error": m.error} if m.error else {})})
    data = {"format": FORMAT, "members": entries, "clock": asdict(clock)}
    summaries = [m.summary for m in members if m.summary]
    if all(m.status != "running" for m in members) and summaries:
        data["pooled"] = pooled_summary(summaries, members[0].parts.cfg)
    atomic_write_json(folder / MANIFEST, data)
    return data


def _result(folder: Path, members: list[Any], manifest: dict[str, Any], note: str | None = None
            ) -> PopulationResult:
    rows = [{"dir": str(m.parts.run_dir), "seed": m.parts.cfg.seed, "status": m.status,
             "summary": m.summary if m.summary is not None else _read_summary(m.parts.run_dir),
             **({"error": m.error} if m.error else {})} for m in members]
    for m in members:
        with contextlib.suppress(Exception):
            m.parts.envs.close()
            m.parts.evaluator.close()
    return PopulationResult(folder, rows, manifest.get("pooled") or pooled_summary(
        [r["summary"] for r in rows if r["summary"]], members[0].parts.cfg), note=note)


def pooled_summary(summaries: list[dict[str, Any]], cfg: RunConfig) -> dict[str, Any]:
    """Over the members: the final evaluation's IQM with its 95% bootstrap interval, how many reached the stop
    threshold (``cfg``'s) and the median (and range) of the env steps to it, the statuses (``folder.pooled``)."""
    return _pooled(summaries, cfg.train.stop_threshold)


__all__ = ["PopulationResult", "train_population", "resume_population", "is_population", "pooled_summary",
           "ConfigError"]
