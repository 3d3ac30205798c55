"""Experiments: grids of runs (``grid``), where they run (``backends``), one trial (``trial``), running what is
left of a grid (``runner``) and its tables (``table``)."""

from dqnlab.experiments.grid import Grid, Trial, grid_names, load_grid

__all__ = ["Grid", "Trial", "grid_names", "load_grid", "run_grid"]


def run_grid(*args, **kwargs):
    from dqnlab.experiments.runner import run_grid as _run

    return _run(*args, **kwargs)
