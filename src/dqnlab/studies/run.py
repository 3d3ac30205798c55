"""The grids the claims need, and running them through the grid runner into one studies folder.

Each claim names a shipped grid or a preset; each such source becomes one grid folder ``<studies>/<name>/``
(``dqnlab compare``'s layout: finished trials are kept, so running again does only what is left). A grid is the
shipped one; a preset becomes a grid of its seeds alone. ``seeds`` replaces every source's seed axis with
``0..seeds-1`` (a preset's default: ``PRESET_SEEDS``), and ``overrides`` (``--set``) apply to every trial. The grid
files actually run are written to ``<studies>/grids/<name>.yaml``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from dqnlab.config import parse_override
from dqnlab.io import atomic_write_text
from dqnlab.studies.schema import Study

PRESET_SEEDS = 3  # a preset's seeds when --seeds is not given, as many as the shipped grids have


def sources(studies: list[Study]) -> list[tuple[str, str]]:
    """(kind, name) of every grid and preset the claims need, in the order the claims first name them."""
    seen: dict[tuple[str, str], None] = {}
    for s in studies:
        for c in s.claims:
            seen[("grid", c.grid) if c.grid is not None else ("preset", c.preset)] = None  # type: ignore[index]
    return list(seen)


def grid_data(kind: str, name: str, seeds: int | None, overrides: list[str]) -> dict[str, Any]:
    """The grid file (as data) that runs one source: the shipped grid, or the preset's seeds."""
    if kind == "grid":
        data = yaml.safe_load((resources.files("dqnlab") / "grids" / f"{name}.yaml").read_text())
        if seeds is not None:
            data["axes"]["seed"] = list(range(seeds))
            # the description's "N seeds each" says what the grid file has; say what this copy has
            data["description"] = re.sub(r"\b\d+ seeds each\b", f"{seeds} seed{'s' if seeds != 1 else ''} each",
                                         data.get("description", ""))
    else:
        n = seeds or PRESET_SEEDS
        data = {"name": name, "description": f"the preset {name}, {n} seed{'s' if n != 1 else ''}, for the studies' "
                "claims", "base": name, "axes": {"seed": list(range(n))}}
    if overrides:
        data["set"] = {**data.get("set", {}), **{".".join(k): v for k, v in map(parse_override, overrides)}}
    return data


def run_sources(studies: list[Study], studies_dir: str | Path, *, seeds: int | None = None,
                overrides: list[str] | None = None, backend: Any = None,
                on_grid: Callable[[str, Any], None] | None = None, **run_grid_kw: Any) -> list[Any]:
    """Run every source the claims of ``studies`` need into ``studies_dir``, one grid after another; returns
    each grid's ``GridResult``. ``on_grid(name, grid)`` hears of each grid before it runs; the rest goes to
    ``run_grid``. Stops after a grid that was interrupted."""
    from dqnlab.experiments.grid import load_grid
    from dqnlab.experiments.runner import run_grid

    studies_dir = Path(studies_dir)
    out = []
    for kind, name in sources(studies):
        path = studies_dir / "grids" / f"{name}.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, yaml.safe_dump(grid_data(kind, name, seeds, overrides or []), sort_keys=False))
        grid = load_grid(path)
        if on_grid is not None:
            on_grid(name, grid)
        result = run_grid(grid, studies_dir / name, backend, **run_grid_kw)
        out.append(result)
        if result.interrupted:
            break
    return out


__all__ = ["PRESET_SEEDS", "sources", "grid_data", "run_sources"]
