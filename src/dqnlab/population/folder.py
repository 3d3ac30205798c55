"""A population folder read back from its files, light to import (no torch): ``population.json``, the members'
run folders and their ``summary.json``, and the pooled summary over them. What the report, ``dqnlab eval``,
``dqnlab record`` and the Python API read; ``run.py`` writes the folder."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dqnlab.errors import RunFolderError

MANIFEST = "population.json"
FORMAT = 1


def is_population(folder: str | Path) -> bool:
    return (Path(folder) / MANIFEST).is_file()


def read_manifest(folder: Path) -> dict[str, Any]:
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text())
        if data.get("format") != FORMAT or not isinstance(data.get("members"), list):
            raise ValueError("unknown format")
        return data
    except (OSError, ValueError) as err:
        raise RunFolderError(f"{Path(folder) / MANIFEST}: not a readable population manifest ({err})") from None


@dataclass
class MemberFolder:
    """One member as its files tell it: ``name`` as population.json writes it (relative to the population
    folder), ``status`` the population's word for it, ``summary`` its summary.json ({} before there is one)."""

    name: str
    path: Path
    seed: int | None
    status: str
    error: str | None = None
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def last_status(self) -> str:
        """The member's own summary.json status where it has one (it may have been resumed alone since), else
        the population's."""
        return str(self.summary.get("status") or self.status)


def read_summary(run_dir: Path) -> dict[str, Any]:
    try:
        data = json.loads((Path(run_dir) / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def members(folder: str | Path) -> list[MemberFolder]:
    folder = Path(folder)
    out = []
    for e in read_manifest(folder)["members"]:
        rel = str(e.get("dir"))
        path = Path(os.path.normpath(folder / rel))
        out.append(MemberFolder(name=rel, path=path, seed=e.get("seed"), status=str(e.get("status")),
                                error=e.get("error"), summary=read_summary(path)))
    return out


def example_member(folder: str | Path) -> str:
    """A member's folder to name in a message: the first member's, or ``seed_0``."""
    try:
        entries = members(folder)
    except RunFolderError:
        entries = []
    return str(Path(folder) / (entries[0].name if entries else "seed_0"))


def not_a_run_folder(folder: str | Path, command: str | None = None) -> str:
    """The message for a population folder given where one run folder is wanted, naming how to address a
    member (``dqnlab <command> POP/seed_0``)."""
    try:
        names = [m.name for m in members(folder)]
    except RunFolderError:
        names = []
    listed = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    what = f"a population of {len(names)} members ({listed})" if names else "a population folder"
    example = example_member(folder)
    how = f"`dqnlab {command} {example}`" if command else example
    return f"{folder} is {what}, not a run folder: name one member's run folder, e.g. {how}"


def pooled(summaries: list[dict[str, Any]], threshold: float | None) -> dict[str, Any]:
    """Over the members' summaries: the final evaluation's IQM with its 95% bootstrap interval, how many reached
    the stop ``threshold`` and the median (and range) of the env steps to it, the statuses."""
    from dqnlab.report.stats import summarize

    finals = [s["final_eval_mean"] for s in summaries if s.get("final_eval_mean") is not None]
    solved = [s["solved_at_step"] for s in summaries if s.get("solved_at_step") is not None]
    out: dict[str, Any] = {"members": len(summaries), "threshold": threshold,
                           "statuses": {st: sum(s.get("status") == st for s in summaries)
                                        for st in sorted({str(s.get("status")) for s in summaries})}}
    if finals:
        out["final_eval_mean"] = summarize(finals)
    out["solved"] = len(solved)
    if solved:
        out["solved_at_step"] = {"median": float(np.median(solved)), "min": int(min(solved)),
                                 "max": int(max(solved))}
    walls = [s["wall_s"] for s in summaries if s.get("wall_s") is not None]
    if walls:
        out["member_wall_s_max"] = float(max(walls))
    return out


__all__ = ["MANIFEST", "FORMAT", "MemberFolder", "is_population", "read_manifest", "read_summary", "members",
           "example_member", "not_a_run_folder", "pooled"]
