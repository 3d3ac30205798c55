"""PNG figures of run folders, drawn with Matplotlib's Agg canvas (no display, no pyplot, no global state).

Each function takes run folders and an output path, writes one PNG (``study0``: several) and returns its path.
Missing files, empty files and missing optional columns give a figure that says "no data" rather than an error.

What each figure shows:

- ``training_curve``: one run's score per training episode (``score``, else ``return``) and its trailing mean over
  ``window`` episodes.
- ``group_band`` / ``training_band``: per group of runs (seeds), the mean over runs of each run's trailing mean per
  episode index, with a min-max (or +-1 std) band across the runs. Runs end at different episodes: each episode
  index is averaged over the runs that reached it, and the figure marks where that number drops.
- ``members_band``: a population's members overlaid against env steps (the training score or return per episode,
  smoothed; or the greedy evaluations), with the median over the members and the interquartile band.
- ``eval_curve``: the greedy evaluations' mean return against env steps, one line per run (and the mean score,
  dashed on a right-hand axis of its own, where it differs from the return).
- ``mountaincar``: study 002's two panels: the car's highest position per episode, with the flag at 0.5, and the
  steps per episode, with the 200-step time limit.
- ``study1``: study 001's figures: action variability (with the most common action's letter) and actions executed
  per episode, and the distance run (QWOP).
- ``crowdnav``: crowd navigation's ends (dqnlab/CrowdNav-v0): the trailing success, collision and timeout rates per
  training episode, and the most common action of each episode with its share of the episode.
- ``study0``: study 000's three figures: episode length per episode; the predicted Q of the action taken against the
  observed discounted return (from values.csv, with the y = x line); epsilon and the loss over env steps.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dqnlab.training.log import read_csv

FLAG_POSITION = 0.5  # MountainCar-v0's goal
TIME_LIMIT = 200  # MountainCar-v0's episode limit
MAX_SCATTER_POINTS = 20_000  # values.csv of a long run has millions of rows; a fixed subsample is drawn

Band = Literal["minmax", "std"]


# ---------------------------------------------------------------- reading


def _column(rows: list[dict[str, str]], name: str) -> np.ndarray:
    """A CSV column as floats; empty, missing or unreadable cells are NaN."""
    out = np.full(len(rows), np.nan)
    for i, row in enumerate(rows):
        cell = row.get(name)
        if cell:
            try:
                out[i] = float(cell)
            except ValueError:
                pass
    return out


def _flag(rows: list[dict[str, str]], name: str) -> np.ndarray:
    """A CSV column of True / False (or 1 / 0) as 1.0 / 0.0; empty, missing or other cells are NaN."""
    out = np.full(len(rows), np.nan)
    for i, row in enumerate(rows):
        cell = (row.get(name) or "").strip().lower()
        if cell in ("true", "1", "1.0"):
            out[i] = 1.0
        elif cell in ("false", "0", "0.0"):
            out[i] = 0.0
    return out


def _has_data(values: np.ndarray) -> bool:
    return bool(values.size) and bool(np.isfinite(values).any())


def _score(rows: list[dict[str, str]]) -> tuple[np.ndarray, str]:
    """The per-episode score where the run logs one, else its return; and which it is."""
    score = _column(rows, "score")
    if _has_data(score):
        return score, "score"
    return _column(rows, "return"), "return"


def metrics(run_dir: Path) -> list[dict[str, str]]:
    return read_csv(Path(run_dir) / "metrics.csv")


def evals(run_dir: Path) -> list[dict[str, str]]:
    return read_csv(Path(run_dir) / "evals.csv")


def has_data(run_dir: Path, file: str, column: str | None = None) -> bool:
    """Whether the run folder's ``file`` has a value (a finite number, or True / False) in ``column``; with
    ``column`` None, whether ``file`` exists. What decides each report panel (``dqnlab.envs.metrics.Panel``)."""
    path = Path(run_dir) / file
    if column is None:
        return path.is_file()
    rows = read_csv(path)
    return _has_data(_column(rows, column)) or _has_data(_flag(rows, column))


def trailing_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` finite values up to each index (fewer at the start); NaN where none."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    x = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(x)
    csum = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    ccount = np.concatenate([[0], np.cumsum(ok)])
    hi = np.arange(1, x.size + 1)
    lo = np.maximum(hi - window, 0)
    count = ccount[hi] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (csum[hi] - csum[lo]) / np.maximum(count, 1), np.nan)


def run_label(run_dir: Path, others: Sequence[Path] = ()) -> str:
    """The folder's name, or its last two parts where another run folder has the same name."""
    run_dir = Path(run_dir)
    if sum(Path(o).name == run_dir.name for o in others) > 1:
        return "/".join(run_dir.parts[-2:])
    return run_dir.name


def run_title(run_dir: Path) -> str:
    """The run's configured name, with its folder's name where the two differ."""
    run_dir = Path(run_dir)
    try:
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        config = None
    name = str(config.get("name") or "") if isinstance(config, dict) else ""
    if not name or name == run_dir.name:
        return run_dir.name
    return f"{name} ({run_dir.name})"


# ---------------------------------------------------------------- drawing


def _figure(rows: int = 1, height: float = 4.0, width: float = 8.0) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=(width, height * rows), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _no_data(ax: Axes, what: str) -> None:
    ax.text(0.5, 0.5, f"no data: {what}", ha="center", va="center", transform=ax.transAxes, color="0.4")


def _save(fig: Figure, out: Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


# ---------------------------------------------------------------- one run


def training_curve(run_dir: Path, out: Path, window: int = 20) -> Path:
    """Score (or return) per training episode, and its trailing mean over ``window`` episodes."""
    rows = metrics(run_dir)
    fig, (ax,) = _figure()
    y, what = _score(rows)
    if _has_data(y):
        x = _column(rows, "episode")
        ax.plot(x, y, color="tab:blue", alpha=0.3, lw=0.8, label=f"{what} per episode")
        ax.plot(x, trailing_mean(y, window), color="tab:blue", lw=2, label=f"trailing mean of {window}")
        ax.legend(loc="best")
    else:
        _no_data(ax, "metrics.csv has no episodes")
    ax.set_xlabel("training episode")
    ax.set_ylabel(what)
    ax.set_title(f"{run_title(run_dir)}: training {what}")
    ax.grid(alpha=0.3)
    return _save(fig, out)


def eval_curve(run_dirs: Sequence[Path], out: Path, labels: Sequence[str] | None = None,
               title: str | None = None) -> Path:
    """Greedy evaluation mean return against env steps, one line per run; the mean score dashed beside it where
    evals.csv has a ``score_mean`` that differs from ``mean``."""
    run_dirs = [Path(r) for r in run_dirs]
    labels = list(labels) if labels is not None else [run_label(r, run_dirs) for r in run_dirs]
    fig, (ax,) = _figure()
    colors = [f"C{i % 10}" for i in range(len(run_dirs))]
    score_ax: Axes | None = None  # the score has a scale of its own (MountainCar: ~1 against -200): right axis
    drawn = 0
    for run_dir, label, color in zip(run_dirs, labels, colors, strict=True):
        rows = evals(run_dir)
        step, mean = _column(rows, "step"), _column(rows, "mean")
        if not _has_data(mean):
            continue
        drawn += 1
        ax.plot(step, mean, marker="o", ms=3, color=color, label=f"{label}: mean return")
        score = _column(rows, "score_mean")
        both = np.isfinite(score) & np.isfinite(mean)
        if both.any() and not np.allclose(score[both], mean[both]):
            score_ax = score_ax or ax.twinx()
            score_ax.plot(step, score, ls="--", marker="x", ms=3, color=color,
                          label=f"{label}: mean score (right axis)")
    if drawn:
        handles, names = ax.get_legend_handles_labels()
        if score_ax is not None:
            more = score_ax.get_legend_handles_labels()
            handles, names = handles + more[0], names + more[1]
            score_ax.set_ylabel("greedy evaluation mean score")
        ax.legend(handles, names, loc="best", fontsize="small" if len(names) > 4 else None)
    else:
        _no_data(ax, "no evaluations in evals.csv")
    ax.set_xlabel("env step")
    ax.set_ylabel("greedy evaluation mean return")
    ax.set_title(title or "greedy evaluations")
    ax.grid(alpha=0.3)
    return _save(fig, out)


def mountaincar(run_dir: Path, out: Path) -> Path:
    """Study 002: the car's highest position per episode (flag at 0.5) and steps per episode (limit 200)."""
    rows = metrics(run_dir)
    episode = _column(rows, "episode")
    fig, (top, bottom) = _figure(rows=2, height=3.2)
    pos = _column(rows, "max_position")
    if _has_data(pos):
        top.plot(episode, pos, color="tab:green", lw=0.9, label="highest position")
    else:
        _no_data(top, "metrics.csv has no max_position")
    top.axhline(FLAG_POSITION, color="tab:red", ls="--", lw=1, label=f"flag ({FLAG_POSITION})")
    top.set_ylabel("highest car position")
    top.set_title(f"{run_title(run_dir)}: MountainCar, per training episode")
    top.legend(loc="lower right")
    length = _column(rows, "length")
    if _has_data(length):
        bottom.plot(episode, length, color="tab:purple", lw=0.9, label="steps")
    else:
        _no_data(bottom, "metrics.csv has no episodes")
    bottom.axhline(TIME_LIMIT, color="tab:red", ls="--", lw=1, label=f"time limit ({TIME_LIMIT})")
    bottom.set_ylabel("steps per episode")
    bottom.set_xlabel("training episode")
    bottom.legend(loc="lower left")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return _save(fig, out)


def study1(run_dir: Path, out: Path) -> Path:
    """Study 001's figures, per training episode: action variability (the most common action's share, Figure
    12) with the most common action's letter where it changes, and beside it QWOP's variability over the 9 key
    combinations that differ (J and N are one), actions executed (Figure 13), and the distance run (QWOP's info;
    left out where the env has none)."""
    rows = metrics(run_dir)
    episode = _column(rows, "episode")
    distance = _column(rows, "distance")
    panels = 3 if _has_data(distance) else 2
    fig, axes = _figure(rows=panels, height=2.8)
    var, top = _column(rows, "variability"), _column(rows, "top_action")
    if _has_data(var):
        axes[0].plot(episode, var, color="tab:blue", lw=0.8, marker="." if len(var) < 50 else None)
        letters = "ABCDEFGHIJKLMNOP"
        last = None
        for e, v, t in zip(episode, var, top, strict=True):  # label the most common action where it changes
            if np.isfinite(t) and t != last and 0 <= t < len(letters):
                axes[0].annotate(letters[int(t)], (e, v), fontsize=7, color="tab:red")
                last = t
        combination = _column(rows, "combination_variability")
        if _has_data(combination):
            axes[0].plot(episode, combination, color="tab:orange", lw=0.8, alpha=0.8,
                         label="over the 9 key combinations")
            axes[0].lines[0].set_label("over the 16 actions")
            axes[0].legend(loc="best", fontsize="small")
    else:
        _no_data(axes[0], "metrics.csv has no variability")
    axes[0].set_ylabel("action variability")
    axes[0].set_title(f"{run_title(run_dir)}: per training episode (letters: the most common action)")
    length = _column(rows, "length")
    if _has_data(length):
        axes[1].plot(episode, length, color="tab:purple", lw=0.8)
    else:
        _no_data(axes[1], "metrics.csv has no episodes")
    axes[1].set_ylabel("actions executed")
    if panels == 3:
        axes[2].plot(episode, distance, color="tab:green", lw=0.8)
        axes[2].set_ylabel("distance (m)")
    axes[-1].set_xlabel("training episode")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, out)


def game_clock_finish_times(rows: list[dict[str, str]]) -> np.ndarray:
    """Each evaluation's fastest finish on the game's clock (NaN where none finished): ``finish_game_time``, or
    in a run folder from before it, the physics ``finish_time`` / 1.2."""
    time = _column(rows, "finish_game_time")
    return time if _has_data(time) else _column(rows, "finish_time") / 1.2


def qwop_evals(run_dir: Path, out: Path, track: float = 100.0) -> Path:
    """QWOP's greedy evaluations against env steps: the distance run (mean and best of the evaluation's episodes;
    the finish at ``track`` m) and, for evaluations whose episodes finished, the fastest race time on the game's
    clock (physics time / 1.2; a folder from before ``finish_game_time`` has its physics time converted)."""
    rows = evals(run_dir)
    step = _column(rows, "step")
    fig, (top, bottom) = _figure(rows=2, height=3.2)
    mean, best = _column(rows, "distance_mean"), _column(rows, "distance_max")
    if _has_data(mean):
        top.plot(step, mean, marker="o", ms=3, color="tab:green", label="mean distance")
        if not np.allclose(mean[np.isfinite(mean)], best[np.isfinite(mean)]):
            top.plot(step, best, ls="--", color="tab:green", alpha=0.6, label="best episode")
    else:
        _no_data(top, "evals.csv has no distance")
    top.axhline(track, color="tab:red", ls="--", lw=1, label=f"finish ({track:g} m)")
    top.set_ylabel("greedy distance (m)")
    top.set_title(f"{run_title(run_dir)}: greedy evaluations")
    top.legend(loc="best", fontsize="small")
    time = game_clock_finish_times(rows)
    if _has_data(time):
        bottom.plot(step, time, marker="o", ms=3, color="tab:purple", label="fastest finish")
        bottom.legend(loc="best", fontsize="small")
    else:
        _no_data(bottom, f"no evaluation finished {track:g} m yet")
    bottom.set_ylabel("race time, game clock (s)")
    bottom.set_xlabel("env step")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return _save(fig, out)


CROWD_ENDS = (("success", "tab:green"), ("collision", "tab:red"), ("timeout", "tab:orange"))


def crowdnav(run_dir: Path, out: Path, window: int = 50) -> Path:
    """Crowd navigation per training episode: the success, collision and timeout rates over the trailing
    ``window`` episodes, and the most common action of each episode (its index) with its share of the episode."""
    rows = metrics(run_dir)
    episode = _column(rows, "episode")
    fig, (rates, actions) = _figure(rows=2, height=3.0)
    ends = {name: _flag(rows, name) for name, _ in CROWD_ENDS}
    if _has_data(ends["success"]):
        for name, color in CROWD_ENDS:
            rates.plot(episode, trailing_mean(ends[name], window), color=color, lw=1.5, label=name)
        rates.legend(loc="best")
    else:
        _no_data(rates, "metrics.csv has no success / collision / timeout")
    rates.set_ylim(-0.03, 1.03)
    rates.set_ylabel(f"rate (trailing {window})")
    rates.set_title(f"{run_title(run_dir)}: how training episodes ended")
    top, share = _column(rows, "top_action"), _column(rows, "variability")
    if _has_data(top):
        actions.scatter(episode, top, s=4, color="tab:blue", label="most common action")
        actions.set_ylabel("most common action")
        twin = actions.twinx()
        twin.plot(episode, trailing_mean(share, window), color="tab:purple", lw=1.2,
                  label=f"its share (trailing {window})")
        twin.set_ylim(0, 1.02)
        twin.set_ylabel("share of the episode")
        handles = actions.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        actions.legend(handles, [h.get_label() for h in handles], loc="best")
    else:
        _no_data(actions, "metrics.csv has no top_action")
    actions.set_xlabel("training episode")
    for ax in (rates, actions):
        ax.grid(alpha=0.3)
    return _save(fig, out)


def study0(run_dir: Path, out_dir: Path) -> list[Path]:
    """Study 000's figures, written into ``out_dir``: ``study0_length.png`` (episode length per episode),
    ``study0_values.png`` (predicted Q of the action taken against the observed discounted return, with y = x;
    only where values.csv exists) and ``study0_epsilon_loss.png`` (epsilon and loss over env steps)."""
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    rows = metrics(run_dir)
    name = run_title(run_dir)
    written = []

    fig, (ax,) = _figure()
    length = _column(rows, "length")
    if _has_data(length):
        ax.plot(_column(rows, "episode"), length, color="tab:blue", lw=0.9)
    else:
        _no_data(ax, "metrics.csv has no episodes")
    ax.set_xlabel("training episode")
    ax.set_ylabel("episode length (steps)")
    ax.set_title(f"{name}: episode length")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "study0_length.png"))

    values_path = run_dir / "values.csv"
    if values_path.exists():
        written.append(_values_scatter(read_csv(values_path), name, out_dir / "study0_values.png"))

    fig, (top, bottom) = _figure(rows=2, height=3.0)
    step = _column(rows, "step")
    eps, loss = _column(rows, "epsilon"), _column(rows, "loss")
    if _has_data(eps):
        top.plot(step, eps, color="tab:orange")
    else:
        _no_data(top, "no epsilon in metrics.csv")
    top.set_ylabel("epsilon")
    top.set_title(f"{name}: exploration and loss (at each episode's end)")
    if _has_data(loss):
        bottom.plot(step, loss, color="tab:red", lw=0.9)
        if np.nanmin(loss) > 0:
            bottom.set_yscale("log")
    else:
        _no_data(bottom, "no loss yet (learning had not started)")
    bottom.set_ylabel("loss (last gradient step)")
    bottom.set_xlabel("env step")
    for a in (top, bottom):
        a.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "study0_epsilon_loss.png"))
    return written


def _values_scatter(rows: list[dict[str, str]], name: str, out: Path) -> Path:
    fig, (ax,) = _figure(width=6.5, height=6.0)
    q, g, episode = _column(rows, "q_taken"), _column(rows, "return"), _column(rows, "episode")
    ok = np.isfinite(q) & np.isfinite(g)
    q, g, episode = q[ok], g[ok], episode[ok]
    if q.size:
        note = ""
        if q.size > MAX_SCATTER_POINTS:
            keep = np.sort(np.random.default_rng(0).choice(q.size, MAX_SCATTER_POINTS, replace=False))
            note = f" ({MAX_SCATTER_POINTS:,} of {q.size:,} steps, drawn at random)"
            q, g, episode = q[keep], g[keep], episode[keep]
        points = ax.scatter(g, q, c=episode, cmap="viridis", s=4, alpha=0.5, linewidths=0)
        fig.colorbar(points, ax=ax, label="training episode")
        lo, hi = float(min(q.min(), g.min())), float(max(q.max(), g.max()))
        ax.plot([lo, hi], [lo, hi], color="k", ls="--", lw=1, label="y = x (a perfect prediction)")
        ax.legend(loc="upper left")
        ax.set_title(f"{name}: predicted vs observed value{note}", fontsize="medium")
    else:
        _no_data(ax, "values.csv has no rows")
        ax.set_title(f"{name}: predicted vs observed value")
    ax.set_xlabel("observed discounted return")
    ax.set_ylabel("predicted Q of the action taken")
    ax.grid(alpha=0.3)
    return _save(fig, out)


# ---------------------------------------------------------------- groups of runs


def _band_series(run_dirs: Sequence[Path], window: int) -> tuple[np.ndarray, np.ndarray, str]:
    """A (runs x episodes) array of trailing means, NaN past each run's end; per-run lengths; score or return."""
    series, whats = [], set()
    for run_dir in run_dirs:
        y, what = _score(metrics(run_dir))
        if _has_data(y):
            series.append(trailing_mean(y, window))
            whats.add(what)
    if not series:
        return np.empty((0, 0)), np.empty(0, dtype=int), "return"
    n = max(s.size for s in series)
    grid = np.full((len(series), n), np.nan)
    for i, s in enumerate(series):
        grid[i, :s.size] = s
    return grid, np.array([s.size for s in series]), "score" if whats == {"score"} else "return"


def group_band(groups: Mapping[str, Sequence[Path]], out: Path, window: int = 20, band: Band = "minmax",
               title: str | None = None) -> Path:
    """One line and band per group of runs (seeds) on one axes: at each episode index, the mean over the runs
    that reached it of their trailing mean over ``window`` episodes, and the min-max (``band="minmax"``) or +-1
    std (``band="std"``) across those runs. Dotted vertical lines mark where a group's run count drops."""
    if band not in ("minmax", "std"):
        raise ValueError(f"band must be 'minmax' or 'std', got {band!r}")
    fig, (ax,) = _figure()
    drawn, whats, notes = 0, set(), []
    for i, (label, run_dirs) in enumerate(groups.items()):
        color = f"C{i % 10}"
        grid, lengths, what = _band_series([Path(r) for r in run_dirs], window)
        if not lengths.size:
            continue
        drawn += 1
        whats.add(what)
        x = np.arange(1, grid.shape[1] + 1)
        count = np.isfinite(grid).sum(axis=0)
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(grid, axis=0)
            if band == "minmax":
                lo, hi = np.nanmin(grid, axis=0), np.nanmax(grid, axis=0)
            else:
                sd = np.nanstd(grid, axis=0)
                lo, hi = mean - sd, mean + sd
        ax.plot(x, mean, color=color, lw=2, label=f"{label}: mean of {lengths.size} run(s)")
        if lengths.size > 1:
            spread = "min-max" if band == "minmax" else "+-1 std"
            ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0, label=f"{label}: {spread} over runs")
        drops = sorted(set(lengths.tolist()))[:-1]
        for end in drops:
            ax.axvline(end + 0.5, color=color, ls=":", lw=1)
        if drops:
            left = ", ".join(f"{int(count[e])} after ep {e}" for e in drops)
            notes.append(f"{label}: {lengths.size} runs to ep {min(lengths)}, then {left}")
    what = "score" if whats == {"score"} else "return"
    if drawn:
        ax.legend(loc="best", fontsize="small" if drawn > 3 else None)
    else:
        _no_data(ax, "no run has episodes in metrics.csv")
    caption = f"trailing mean of {window} episodes; each episode averaged over the runs that reached it"
    if notes:
        caption += "\n" + "\n".join(notes[:6]) + ("\n..." if len(notes) > 6 else "")
    ax.set_title((title + "\n" if title else "") + caption, fontsize="small")
    ax.set_xlabel("training episode")
    ax.set_ylabel(what)
    ax.grid(alpha=0.3)
    return _save(fig, out)


def training_band(run_dirs: Sequence[Path], out: Path, label: str, window: int = 20, band: Band = "minmax",
                  title: str | None = None) -> Path:
    """``group_band`` for one group: the seeds of one setting."""
    return group_band({label: run_dirs}, out, window=window, band=band, title=title)


MAX_BAND_POINTS = 500  # the common env-step grid of a population's median training curve
END_SLACK = 0.01  # a member whose last env step is this close (a share of the x range) to the end reaches the end


def _hold(x: np.ndarray, y: np.ndarray, grid: np.ndarray, end: float) -> np.ndarray:
    """``y`` of the last ``x`` at or before each grid point (x sorted); NaN before ``x[0]`` and after ``end``."""
    idx = np.searchsorted(x, grid, side="right") - 1
    out = np.where(idx >= 0, y[np.clip(idx, 0, None)], np.nan)
    return np.where(grid > end, np.nan, out)


def _steps_values(rows: list[dict[str, str]], y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = _column(rows, "step")
    ok = np.isfinite(x) & np.isfinite(y)
    order = np.argsort(x[ok], kind="stable")
    return x[ok][order], y[ok][order]


def _median_band(stacked: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per column of a (members x points) array with NaN where a member is absent: how many are present, and the
    25th, 50th and 75th percentiles over those (NaN where none is)."""
    count = np.isfinite(stacked).sum(axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a column without members: NaN, not drawn
        q25, med, q75 = np.nanpercentile(stacked, [25, 50, 75], axis=0)
    return count, q25, med, q75


def members_band(run_dirs: Sequence[Path], out: Path, kind: Literal["training", "evals"] = "training",
                 window: int = 20, labels: Sequence[str] | None = None, title: str | None = None) -> Path:
    """A population's members overlaid, one thin line each, against env steps, with the median over the members
    and their interquartile band. ``kind="training"``: the score (or return) per training episode smoothed over
    ``window`` episodes; the median at each env step takes each member's value of its latest episode, up to the
    member's last env step (its last episode or evaluation). ``kind="evals"``: the greedy evaluations' mean
    return; the members evaluate on one shared clock, so the median of the k-th evaluations is drawn at the median
    of their env steps. Where a member stopped early, the median is over the others; the title says where."""
    if kind not in ("training", "evals"):
        raise ValueError(f"kind must be 'training' or 'evals', got {kind!r}")
    run_dirs = [Path(r) for r in run_dirs]
    labels = list(labels) if labels is not None else [run_label(r, run_dirs) for r in run_dirs]
    series, whats = [], set()
    for run_dir, label in zip(run_dirs, labels, strict=True):
        train_rows, eval_rows = metrics(run_dir), evals(run_dir)
        ev_x, ev_y = _steps_values(eval_rows, _column(eval_rows, "mean"))
        if kind == "training":
            y, what = _score(train_rows)
            x, y = _steps_values(train_rows, trailing_mean(y, window))
            whats.add(what)
        else:
            x, y = ev_x, ev_y
        if x.size:
            series.append((label, x, y, max(x[-1], ev_x[-1] if ev_x.size else x[-1])))
    fig, (ax,) = _figure()
    what = whats.pop() if len(whats) == 1 else "return"
    note = ""
    if series:
        many = len(series) > 10
        for i, (label, x, y, _) in enumerate(series):
            ax.plot(x, y, lw=0.8, alpha=0.45, color="tab:blue" if many else f"C{i % 10}",
                    label=(f"each of {len(series)} members" if i == 0 else None) if many else label)
        if kind == "training":
            steps = np.unique(np.concatenate([x for _, x, _, _ in series]))
            grid = steps if steps.size <= MAX_BAND_POINTS else np.linspace(steps[0], steps[-1], MAX_BAND_POINTS)
            slack = END_SLACK * float(grid[-1] - grid[0])
            stacked = np.stack([_hold(x, y, grid, end + slack) for _, x, y, end in series])
        else:
            width = max(x.size for _, x, _, _ in series)
            stacked, at = np.full((len(series), width), np.nan), np.full((len(series), width), np.nan)
            for i, (_, x, y, _) in enumerate(series):
                stacked[i, :x.size], at[i, :x.size] = y, x
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                grid = np.nanmedian(at, axis=0)
        count, q25, med, q75 = _median_band(stacked)
        shown = count > 0
        if len(series) > 1:
            ax.fill_between(grid[shown], q25[shown], q75[shown], color="0.3", alpha=0.2, lw=0,
                            label="interquartile band")
        ax.plot(grid[shown], med[shown], color="k", lw=2.2, label=f"median over {len(series)} members")
        ax.legend(loc="best", fontsize="small" if len(series) > 4 else None)
        full = np.flatnonzero(count == len(series))
        if full.size and count[shown][-1] < len(series):
            note = (f"\nall {len(series)} members to env step {grid[full[-1]]:.0f}, {int(count[shown][-1])} at the "
                    "end; the median is over the members still there")
    else:
        _no_data(ax, "no member has " + ("episodes in metrics.csv" if kind == "training" else "evaluations"))
    default = "training, per member" if kind == "training" else "greedy evaluations, per member"
    ax.set_title((title or default) + note, fontsize="small" if note else "medium")
    ax.set_xlabel("env step")
    ax.set_ylabel(f"{what} (trailing mean of {window})" if kind == "training" else "greedy evaluation mean return")
    ax.grid(alpha=0.3)
    return _save(fig, out)

__all__ = ["training_curve", "training_band", "group_band", "eval_curve", "members_band", "mountaincar", "study0",
           "trailing_mean", "has_data", "FLAG_POSITION", "TIME_LIMIT"]
