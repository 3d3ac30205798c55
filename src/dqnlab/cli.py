"""The ``dqnlab`` command. The only place that parses arguments; it calls the library and turns its errors into
clear messages and exit codes (2: a config, folder or checkpoint the command cannot use)."""

from __future__ import annotations

import contextlib
import gc
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from dqnlab.config import ConfigError
from dqnlab.errors import RunStopped

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="dqnlab: train, evaluate, resume and compare deep Q-learning agents. Run `dqnlab COMMAND --help` for "
    "details.",
)
out = Console(soft_wrap=True)
err = Console(stderr=True)

SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", help="override a config field: section.key=value (repeatable), e.g. agent.lr=1e-3"),
]


def _fail(message: str, code: int = 2) -> None:
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, markup=True, soft_wrap=True)
    raise typer.Exit(code)


def _note_if_live(folder: Path) -> None:
    """Readers of a folder that a training, resume or grid still writes go on, after a note on stderr."""
    from dqnlab.lock import still_training_note

    note = still_training_note(folder)
    if note:
        err.print(escape(note), highlight=False, soft_wrap=True)


CheckpointOpt = Annotated[
    str | None,
    typer.Option("--checkpoint", help="which weights: STEP (the env step of a checkpoint kept), best or last "
                 "(default last)"),
]


def _user_errors():
    from dqnlab.errors import RunFolderError
    from dqnlab.training.checkpoint import CheckpointError

    return (ConfigError, CheckpointError, RunFolderError)


# The garbage collector of the dqnlab process (main() only: the commands called in-process, as the tests do, leave
# it alone). Importing torch and the rest makes ~190k long-lived objects, and the collections they trigger find no
# garbage (~0.3 s of a start-up of ~1.5 s); the interpreter's shutdown walks them all again (~0.3 s more). So
# main() starts with the collector off; a training turns it back on once its imports are done, with the objects
# made so far frozen (never walked again), and every other command turns it on at once; at exit, one collection,
# then everything is frozen for the shutdown. A run's numbers do not depend on when the collector runs.
_gc_paused = False


def _imports_done() -> None:
    """Turn the collector back on if main() paused it, with what start-up made frozen."""
    global _gc_paused
    if _gc_paused:
        _gc_paused = False
        gc.freeze()
        gc.enable()


@app.callback()
def _before_command(ctx: typer.Context) -> None:
    if ctx.invoked_subcommand not in ("train", "resume"):  # those turn it on after their imports
        _imports_done()


def _training(start):
    """Run ``start()`` (a training or resume), turning its errors into messages and exit codes."""
    _imports_done()
    try:
        return start()
    except _user_errors() as e:
        _fail(str(e))
    except RunStopped as e:
        _fail(str(e), code=1)
    except KeyboardInterrupt:
        _fail("interrupted at once (second Ctrl-C); the last checkpoint on disk is kept", code=130)


@app.command()
def train(
    config: Annotated[str, typer.Argument(help="a preset name (see `dqnlab presets`) or a YAML file")],
    seed: Annotated[int | None, typer.Option(help="the run's seed (overrides the config)")] = None,
    seeds: Annotated[str | None, typer.Option(help="train these seeds together in one process, a population "
                                              "(e.g. 0-9 or 0,3,7): a run folder per seed under --out, and a "
                                              "pooled summary")] = None,
    out_dir: Annotated[Path | None, typer.Option("--out", help="run folder (default runs/<preset name>, or "
                                                 "runs/<file stem> for FILE.yaml)")] = None,
    set_: SetOpt = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing run folder (not one still being "
                                            "written)")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line")] = False,
    tensorboard: Annotated[bool, typer.Option(help="also write TensorBoard event files (run folder's tb/)")]
    = False,
) -> None:
    """Train an agent from a preset or a YAML config, into a run folder (default runs/<preset name>, or
    runs/<file stem> for a YAML file, whatever `name` it holds)."""
    from dqnlab.config import default_run_dir, load_config

    overrides = [*(set_ or []), *(["train.tensorboard=true"] if tensorboard else [])]
    try:  # before torch is imported: a mistake in the config is told at once
        if seed is not None and seeds is not None:
            raise ConfigError("--seed and --seeds both given: give --seed for one run, --seeds for a population")
        cfg = load_config(config, overrides, seed)
        _check_env_id(cfg.env.id)
        if seeds is not None:
            from dqnlab.population.members import parse_seeds

            seed_list = parse_seeds(seeds)
    except ConfigError as e:
        _fail(str(e))
    folder = out_dir if out_dir is not None else default_run_dir(config, cfg)
    if seeds is not None:
        from dqnlab.population.members import slower_stacked, with_seeds
        from dqnlab.population.run import train_population

        slower = slower_stacked(cfg) if len(seed_list) > 1 else None
        if slower:
            err.print(escape(f"note: {slower}: a stacked gradient step of these members costs 1.3-2.5x each "
                             "member's own (benchmarks/stacked_learn.py --conv), so one seed after another, or "
                             "`dqnlab compare --fuse auto`, which trains them apart, is faster here"),
                      highlight=False, soft_wrap=True)

        pop = _training(lambda: train_population(with_seeds(cfg, seed_list), folder, progress=not quiet,
                                                 overwrite=overwrite))
        _print_population(pop)
        return
    from dqnlab.training.run import run

    result = _training(lambda: run(cfg, folder, progress=not quiet, overwrite=overwrite))
    _print_summary(result.run_dir, result.summary)


def _check_env_id(env_id: str) -> None:
    from dqnlab.envs import check_env_id

    check_env_id(env_id)


@app.command()
def resume(
    run_dir: Annotated[Path, typer.Argument(help="a run folder with a checkpoint")],
    set_: SetOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line")] = False,
) -> None:
    """Continue an interrupted run from its newest checkpoint to its configured end; --set changes its config
    first (e.g. train.total_steps=200000 trains a finished run longer; env, net and the replay's shape stay)."""
    from dqnlab.population.run import is_population, resume_population
    from dqnlab.training.run import resume as _resume

    if is_population(run_dir):
        if set_:
            _fail(f"{run_dir} is a population: --set is taken by its members' folders one at a time "
                  f"(dqnlab resume {run_dir}/<member> --set ...), not by the population")
        pop = _training(lambda: resume_population(run_dir, progress=not quiet))
        if pop.note:
            out.print(f"{escape(str(run_dir))}: {pop.note}", highlight=False)
        _print_population(pop)
        return
    result = _training(lambda: _resume(run_dir, overrides=set_, progress=not quiet))
    if result.note:
        out.print(f"{escape(str(run_dir))}: {result.note}", highlight=False)
    if result.resumed_from is not None:
        path, step = result.resumed_from
        out.print(f"resumed from {escape(path)} (env step {step})", highlight=False)
    _print_summary(result.run_dir, result.summary)


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="a run folder with a checkpoint, or a population folder (each "
                                            "member)")],
    episodes: Annotated[int, typer.Option(min=1, help="episodes to play")] = 10,
    seed: Annotated[int | None, typer.Option(help="seed of the first episode (default: apart from training's)")]
    = None,
    epsilon: Annotated[float | None, typer.Option(min=0.0, max=1.0, help="random actions this often (default: "
                                                  "the run's explore.eval_epsilon; 0 = greedy)")] = None,
    checkpoint: CheckpointOpt = None,
    best: Annotated[bool, typer.Option(help="the best-evaluated weights (= --checkpoint best)")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Evaluate a trained run as its evaluations during training did (greedy, or at the run's
    explore.eval_epsilon; --epsilon overrides it): mean, std, min and max of the returns (and study 002's score,
    on MountainCar-v0), then the evaluation metrics of the env's metrics families, a line each (QWOP: distance, the
    shares finished and fell, the fastest race time on the game's clock; dqnlab/CrowdNav-v0: success, collision
    and timeout rates, mean time to goal, path length and discomfort frequency). Says which checkpoint and env
    step it used (--json: "checkpoint", "step", "epsilon"). On a population folder: each member so, a line each,
    then the mean and IQM of the members' means (--json: {"population", "members": [...], "pooled"})."""
    _note_if_live(run_dir)
    from dqnlab.envs.metrics import eval_lines
    from dqnlab.population.folder import is_population
    from dqnlab.training.evaluate import evaluate_run

    if is_population(run_dir):
        _eval_population(run_dir, episodes, seed, epsilon, checkpoint, best, as_json)
        return
    try:
        result = evaluate_run(run_dir, episodes=episodes, seed=seed, best=best, epsilon=epsilon,
                              checkpoint=checkpoint)
    except _user_errors() as e:
        _fail(str(e))
    d = result.as_dict()
    if as_json:
        sys.stdout.write(json.dumps(d) + "\n")
        return
    acting = "greedy" if d["epsilon"] == 0 else f"epsilon {d['epsilon']:g} (a random action that often)"
    out.print(f"checkpoint {escape(d['checkpoint'])} (env step {d['step'] if d['step'] is not None else '?'}), "
              f"{acting}", highlight=False, soft_wrap=True)
    out.print(
        f"{escape(str(run_dir))}: {d['episodes']} episodes  mean {d['mean_return']:.2f}  std {d['std_return']:.2f}  "
        f"min {d['min_return']:.2f}  max {d['max_return']:.2f}"
        + (f"  score {d['mean_score']:.2f}" if d["scores"] != d["returns"] else ""),
        highlight=False, soft_wrap=True,
    )
    for line in eval_lines(result.info_summary()):
        out.print(line, highlight=False, soft_wrap=True)


def _eval_population(folder: Path, episodes: int, seed: int | None, epsilon: float | None, checkpoint: str | None,
                     best: bool, as_json: bool) -> None:
    """``dqnlab eval`` on a population folder: every member, a line each, then the pooled numbers."""
    from dqnlab.population.evaluate import evaluate_population

    try:
        pop = evaluate_population(folder, episodes=episodes, seed=seed, best=best, epsilon=epsilon,
                                  checkpoint=checkpoint)
    except _user_errors() as e:
        _fail(str(e))
    if as_json:
        sys.stdout.write(json.dumps(pop.as_dict()) + "\n")
        return
    which = "best" if best else (checkpoint or "last")
    done = [m for m in pop.members if "error" not in m]
    eps = done[0]["epsilon"]
    acting = "greedy" if eps == 0 else f"epsilon {eps:g} (a random action that often)"
    out.print(f"population {escape(str(folder))}: {len(pop.members)} members, each at its {escape(str(which))} "
              f"checkpoint, {acting}", highlight=False, soft_wrap=True)
    for m in pop.members:
        if "error" in m:
            out.print(f"  {escape(m['member'])}: not evaluated: {escape(m['error'])}", highlight=False, soft_wrap=True)
            continue
        out.print(f"  {escape(m['member'])}: {m['episodes']} episodes  mean {m['mean_return']:.2f}  std "
                  f"{m['std_return']:.2f}  min {m['min_return']:.2f}  max {m['max_return']:.2f}"
                  + (f"  score {m['mean_score']:.2f}" if m["scores"] != m["returns"] else "")
                  + f"  (env step {m.get('step', '?')})", highlight=False, soft_wrap=True)
    p, r = pop.pooled, pop.pooled["mean_return"]
    few = "; few members: little more than their range" if r["few"] else ""
    out.print(f"pooled over {p['evaluated']} of {p['members']} members: mean return {r['mean']:.2f}, IQM "
              f"{r['iqm']:.2f} (95% bootstrap interval {r['ci_low']:.2f} to {r['ci_high']:.2f}{few})",
              highlight=False, soft_wrap=True)


class _GridProgressLine:
    """The grid's progress while trials run: a live line on a terminal; otherwise a plain line when the counts
    change, and every ``every_s`` seconds."""

    def __init__(self, every_s: float = 5.0):
        self.every_s = every_s
        self.live = None
        self._last = 0.0
        self._counts: tuple[int, int, int] | None = None
        if out.is_terminal:
            from rich.live import Live

            self.live = Live("", console=out, transient=True, auto_refresh=False)

    def __enter__(self) -> _GridProgressLine:
        if self.live is not None:
            self.live.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.live is not None:
            self.live.stop()

    def __call__(self, progress) -> None:
        from rich.text import Text

        from dqnlab.experiments.runner import progress_text

        line = progress_text(progress)
        if self.live is not None:
            self.live.update(Text(line), refresh=True)
            return
        counts = (progress.done, len(progress.running), progress.left)
        if counts != self._counts or time.monotonic() - self._last >= self.every_s:
            self._last, self._counts = time.monotonic(), counts
            out.print(line, highlight=False, markup=False)


@app.command()
def compare(
    grid: Annotated[str, typer.Argument(help="a grid file (YAML) or the name of a shipped grid (src/dqnlab/grids; "
                                             "a name it does not know gets the list)")],
    backend: Annotated[str, typer.Option(help="where trials run: local (a process pool) or ray")] = "local",
    workers: Annotated[int | None, typer.Option(min=1, help="trials at once (default: the CPU count)")] = None,
    address: Annotated[str | None, typer.Option(help="ray: the cluster to join (default: start a local Ray)")]
    = None,
    out_dir: Annotated[Path | None, typer.Option("--out", help="grid folder (default runs/<grid name>)")] = None,
    overwrite: Annotated[bool, typer.Option(help="discard this grid folder's results and start afresh")] = False,
    report: Annotated[bool, typer.Option(help="write report.html with the table and plots at the end")] = True,
    list_: Annotated[bool, typer.Option("--list", help="list the trials and their state, and the population "
                                        "each trial to run would join; run nothing")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line, no line per trial")] = False,
    fuse: Annotated[str, typer.Option(help="auto: the trials that can share a population (same env, network, "
                                      "replay shape; any seed, lr, gamma...) train together in one process, "
                                      "up to 64 each, cut so that every worker has work; off: every trial in a "
                                      "process of its own")] = "auto",
) -> None:
    """Run a grid of trials in parallel; finished trials are kept, so running it again does only what is left.
    Writes table.md, table.csv, trials.csv and report.html in the grid folder. Ctrl-C, or SIGINT / SIGTERM to
    this process, stops the running trials with a checkpoint (exit 130); the same command again resumes them."""
    from dqnlab.experiments import load_grid
    from dqnlab.experiments.backends import make_backend
    from dqnlab.experiments.fuse import check_fuse
    from dqnlab.experiments.runner import run_grid

    try:
        check_fuse(fuse)
        spec = load_grid(grid)
        pool = make_backend(backend, workers, address)
    except _user_errors() as e:
        _fail(str(e))
    if list_:
        _list_grid(spec, out_dir if out_dir is not None else Path("runs") / spec.name, pool, fuse)
        return
    total = len(spec.trials)
    seen = {"n": 0}

    def on_event(kind, trial, record):
        if kind == "start" or quiet:
            return
        if kind in ("finished", "skipped", "failed"):
            seen["n"] += 1
        where = f"[{seen['n']}/{total}] {escape(trial.id)}"
        if kind == "finished":
            s = record["summary"]
            score = s.get("final_eval_score")
            together = f" (in {escape(record['population'])})" if record.get("population") else ""
            out.print(f"{where}: finished in {record['wall_s']:.1f} s{together}, final score "
                      f"{'-' if score is None else format(score, '.2f')}, {s['episodes']} episodes, "
                      f"{s['env_steps']} env steps", highlight=False)
        elif kind == "skipped":
            out.print(f"{where}: finished before, kept", highlight=False)
        elif kind == "retry":
            out.print(f"{where}: [yellow]failed, retrying once[/]: {escape(trial.error.splitlines()[0])}",
                      highlight=False)
        elif kind == "failed":
            out.print(f"{where}: [red]failed twice[/]: {escape(trial.error.splitlines()[0])}", highlight=False)
        elif kind == "interrupted" and record is not None:
            out.print(f"{where}: interrupted after a checkpoint at env step {record['summary']['env_steps']}",
                      highlight=False)
        elif kind == "interrupted":  # a second signal: stopped at once
            out.print(f"{where}: interrupted at once; it resumes from its last checkpoint, if any", highlight=False)

    progress = None if quiet else _GridProgressLine()
    try:
        with progress or contextlib.nullcontext():
            result = run_grid(spec, out_dir, pool, overwrite=overwrite, on_event=on_event, on_progress=progress,
                              fuse=fuse)
    except _user_errors() as e:
        _fail(str(e))
    counts = ", ".join(f"{n} {k}" for k, n in sorted(result.counts.items()))
    out.print(f"[bold]{spec.name}[/]: {counts} in {result.wall_s:.1f} s; {escape(str(result.out_dir / 'table.md'))}",
              highlight=False)
    if (result.out_dir / "table.md").exists():
        sys.stdout.write((result.out_dir / "table.md").read_text())
        sys.stdout.flush()
    if report and result.counts.get("finished"):
        from dqnlab.report.html import write_report

        out.print(f"report: {escape(str(write_report(result.out_dir)))}", highlight=False)
    if result.interrupted:
        out.print(f"interrupted: run `dqnlab compare {escape(grid)}"
                  f"{'' if out_dir is None else ' --out ' + escape(str(out_dir))}` again to finish", highlight=False)
        raise typer.Exit(130)
    if result.counts.get("failed"):
        raise typer.Exit(1)


def _list_grid(spec, folder: Path, pool, fuse: str) -> None:
    """``compare --list``: each trial's state, and the population it runs in (a live marker says so) or would
    join (the plan a run would make now)."""
    from dqnlab.experiments.fuse import plan, population_of
    from dqnlab.experiments.runner import TrialState, workers_of
    from dqnlab.experiments.trial import running_marker, trial_status

    _note_if_live(folder)
    states = [TrialState(t.id, t.labels, t.folder, t.config_sha, status=trial_status(folder, t.id, t.folder))
              for t in spec.trials]
    todo = [s for s in states if s.status not in ("finished", "running")]
    joins = population_of(plan(spec, folder, todo, workers_of(pool), fuse))
    for t, s in zip(spec.trials, states, strict=True):
        where = joins.get(t.id)
        if s.status == "running":
            where = (running_marker(folder, t.id) or {}).get("population")
        typer.echo(f"{t.id:<48} {s.status:<11} {t.config.env.id} {t.config.net.name}"
                   f"{'  ' + where if where else ''}")
    typer.echo(f"{len(spec.trials)} trials; grid folder {folder}")


@app.command()
def tune(
    config: Annotated[str, typer.Argument(help="the base: a preset name or a YAML file")],
    space: Annotated[str, typer.Option(help="the search space: a YAML file (params, objective, budget, sampler, "
                                       "pruner) or a shipped space: lunarlander, crowdnav, cartpole-tiny")],
    trials: Annotated[int, typer.Option(min=1, help="trials the study is to hold (those it holds count: the same "
                                        "command with a larger number continues it)")] = 20,
    workers: Annotated[int, typer.Option(min=1, help="Optuna workers on the shared study, each in a process "
                                         "of its own (1: in this process)")] = 1,
    backend: Annotated[str, typer.Option(help="where workers run: local (processes) or ray")] = "local",
    address: Annotated[str | None, typer.Option(help="ray: the cluster to join (default: start a local Ray)")]
    = None,
    storage: Annotated[str | None, typer.Option(help="the study's database, any SQLAlchemy URL (default "
                                                "sqlite:///OUT/tune.db); several machines may share one")] = None,
    study: Annotated[str | None, typer.Option(help="the study's name in the storage (default: the --out "
                                              "folder's name)")] = None,
    out_dir: Annotated[Path | None, typer.Option("--out", help="tune folder (default runs/tune-<base name>)")]
    = None,
    timeout: Annotated[float | None, typer.Option(min=0.0, help="start no trial after this many seconds")] = None,
    seed: Annotated[int | None, typer.Option(help="the base seed (a trial's seeds are it, +1, ...)")] = None,
    set_: SetOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress lines")] = False,
) -> None:
    """Search hyperparameters with Optuna: TPE by default, bad trials pruned from their evaluations. Each trial
    is a run folder (a population folder for several seeds) under OUT/trials/; the study lives in a database,
    so the same command again continues it (trials a killed process left running rerun). Writes OUT/best.yaml
    (a preset: `dqnlab train OUT/best.yaml`), OUT/trials.csv, and `dqnlab report OUT` draws the search."""
    from dqnlab.config import load_raw

    try:
        if backend not in ("local", "ray"):
            raise ConfigError(f"--backend = {backend!r}: allowed are 'local', 'ray'")
        if address and backend != "ray":
            raise ConfigError("--address is for --backend ray; the local backend runs on this machine")
        from dqnlab.tune.search import prepare

        name = load_raw(config).get("name") if not Path(config).suffix else Path(config).stem
        folder = out_dir if out_dir is not None else Path("runs") / f"tune-{name or 'run'}"
        s = prepare(config, space, folder, overrides=set_ or [], storage=storage, study_name=study, seed=seed)
    except ConfigError as e:
        _fail(str(e))
    held = s.study.get_trials(deepcopy=False)
    if not quiet:
        what = f"continues study {escape(s.study_name)!r} ({len(held)} trials)" if s.resumed else \
            f"new study {escape(s.study_name)!r}"
        out.print(f"tune {escape(str(s.out))}: {what}, {s.space.objective.direction} "
                  f"{s.space.objective.metric}, {s.space.budget.seeds} seed(s) x {s.space.budget.total_steps} "
                  f"env steps a trial, {workers} worker(s) ({backend})", highlight=False)
        if s.recovered:
            many = len(s.recovered) > 1
            out.print(f"  trial{'s' if many else ''} {', '.join(map(str, s.recovered))} {'were' if many else 'was'} "
                      "left running by a process that is gone: failed, its params enqueued again", highlight=False)
    from dqnlab.tune.search import progress_counts, search

    last: dict[str, object] = {}

    def tick() -> None:
        counts = progress_counts(s)
        if counts != last.get("counts") and not quiet and counts["counted"]:
            last["counts"] = counts
            line = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()) if k != "counted")
            out.print(f"  {counts['counted']}/{trials} trials: {line}", highlight=False)

    def on_trial(t) -> None:
        if quiet:
            return
        a = t.user_attrs
        value = "-" if t.value is None else format(t.value, ".4g")
        why = f": {escape(str(a['error']).splitlines()[0])}" if a.get("error") else ""
        out.print(f"  trial {t.number}: {t.state.name.lower()}, value {value}, {a.get('env_steps', '-')} env steps"
                  f"{why}", highlight=False)

    try:
        result = search(s, trials, workers=workers, backend=backend, address=address, timeout_s=timeout, tick=tick,
                        on_trial=on_trial)
    except ConfigError as e:
        _fail(str(e))
    _print_tune(result)
    if result.interrupted:
        out.print("interrupted: the same command again continues the study", highlight=False)
        raise typer.Exit(130)


def _print_tune(result) -> None:
    """The trials as a table, then the best one and where best.yaml is."""
    import csv as _csv

    from rich.table import Table

    s, r = result.search, result.outputs
    rows = list(_csv.DictReader((s.out / "trials.csv").open()))
    params = [c for c in (rows[0].keys() if rows else []) if c in s.space.params]
    table = Table(title=f"study {s.study_name} ({len(rows)} trials)", title_justify="left")
    for col in ("#", "state", "value", *params, "env steps"):
        table.add_column(col, justify="left" if col == "state" else "right")

    def num(v: str) -> str:
        try:
            return format(float(v), ".4g")
        except ValueError:
            return v or "-"

    for row in rows:
        table.add_row(row["number"], row["state"], num(row["value"]), *(num(row[p]) for p in params),
                      row["env_steps"] or "-")
    out.print(table)
    counts = ", ".join(f"{n} {k}" for k, n in sorted(r["counts"].items()))
    out.print(f"{counts or 'no trials'} in {result.wall_s:.1f} s; pruning left {r['steps_not_spent']} env steps "
              f"unspent ({r['env_steps']} spent)", highlight=False)
    if r.get("best"):
        b = r["best"]
        out.print(f"best: trial {b['number']}, {s.space.objective.metric} {b['value']:.4g}; "
                  f"{escape(str(s.out / 'best.yaml'))} (dqnlab train {escape(str(s.out / 'best.yaml'))})",
                  highlight=False)


@app.command()
def studies(
    run: Annotated[bool, typer.Option("--run", help="first run the grids and presets the claims need (finished "
                                      "trials are kept, so running again does only what is left)")] = False,
    out_dir: Annotated[Path, typer.Option("--out", help="the studies folder: a grid folder per grid or preset, "
                                          "STUDIES.md, studies.json")] = Path("runs/studies"),
    seeds: Annotated[int | None, typer.Option(min=1, help="with --run: seeds 0..N-1 for every grid and preset "
                                              "(default: each grid's own, 3 for a preset)")] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="trials at once (default: the CPU count)")] = None,
    only: Annotated[str | None, typer.Option(help="run and print these studies only, e.g. 000,002 (STUDIES.md and "
                                             "the README still hold every study's claims)")] = None,
    readme: Annotated[Path | None, typer.Option(help="rewrite the table between the file's "
                                                "<!-- studies:begin --> and <!-- studies:end --> markers")] = None,
    claims: Annotated[Path | None, typer.Option(help="a claims file (default: the shipped one)")] = None,
    set_: SetOpt = None,
    fuse: Annotated[str, typer.Option(help="with --run: as `dqnlab compare --fuse`")] = "auto",
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line, no line per trial")] = False,
) -> None:
    """Each study's claims against dqnlab's results: STUDIES.md (study, the claim in its words, what measures it,
    dqnlab's result with its 95% interval over seeds, the verdict, and why where it is not reproduced). Without
    --run it tabulates what the studies folder holds (a claim whose trials have not finished: "not run")."""
    from dqnlab.experiments.backends import make_backend
    from dqnlab.experiments.fuse import check_fuse
    from dqnlab.studies import load_claims
    from dqnlab.studies import table as st
    from dqnlab.studies.run import run_sources

    try:
        check_fuse(fuse)
        spec = load_claims(claims)
        chosen = spec.select([f"{int(s):03d}" if s.strip().isdigit() else s.strip() for s in only.split(",")
                              if s.strip()] if only else None)
        if set_ and not run:
            raise ConfigError("--set changes the runs: give it with --run")
    except _user_errors() as e:
        _fail(str(e))
    interrupted = failed = False
    if run:
        def on_grid(name, grid) -> None:
            if not quiet:
                out.print(f"[bold]{escape(name)}[/]: {len(grid.trials)} trials into "
                          f"{escape(str(out_dir / name))}", highlight=False)

        def on_event(kind, trial, record) -> None:
            if quiet or kind not in ("finished", "failed"):
                return
            what = "finished" if kind == "finished" else "[red]failed[/]"
            out.print(f"  {escape(trial.id)}: {what}", highlight=False)

        progress = None if quiet else _GridProgressLine()
        try:
            with progress or contextlib.nullcontext():
                done = run_sources(chosen, out_dir, seeds=seeds, overrides=list(set_ or []),
                                   backend=make_backend("local", workers), on_grid=on_grid, on_event=on_event,
                                   on_progress=progress, fuse=fuse)
        except _user_errors() as e:
            _fail(str(e))
        interrupted = any(r.interrupted for r in done)
        failed = any(r.counts.get("failed") for r in done)
    command = "dqnlab studies --run" + (f" --seeds {seeds}" if seeds else "") \
        + (f" --out {out_dir}" if out_dir != Path("runs/studies") else "") + "".join(f" --set {x}" for x in set_ or [])
    rows = st.results(spec.studies, out_dir)  # STUDIES.md and the README hold every study; --only what is printed
    path = st.write(rows, out_dir, command)
    sys.stdout.write(st.markdown_table([r for r in rows if r.study in {s.study for s in chosen}]))
    sys.stdout.flush()
    out.print(f"written: {escape(str(path))}", highlight=False)
    if readme is not None:
        try:
            st.rewrite_readme(readme, st.markdown_table(rows) + f"\nWritten by `{command}`.\n")
        except ValueError as e:
            _fail(str(e))
        out.print(f"rewritten: the table in {escape(str(readme))}", highlight=False)
    if interrupted:
        out.print("interrupted: run the same command again to finish", highlight=False)
        raise typer.Exit(130)
    if failed:
        raise typer.Exit(1)


@app.command("report")
def report_(
    folder: Annotated[Path, typer.Argument(help="a run folder, a grid folder or a population folder")],
    trial_reports: Annotated[bool, typer.Option(help="grid or population: also a report per trial (member), "
                                                "linked from the folder's")] = False,
) -> None:
    """Write report.html (config, summary, table, every plot; self-contained, opens offline) into a run, grid or
    population folder (a population's: the pooled summary, a row per member, the members' curves overlaid with
    their median)."""
    _note_if_live(folder)
    from dqnlab.report.html import write_report

    try:
        path = write_report(folder, trial_reports=trial_reports)
    except _user_errors() as e:
        _fail(str(e))
    out.print(f"report: {escape(str(path))}", highlight=False)


@app.command()
def record(
    run_dir: Annotated[Path, typer.Argument(help="a run folder with a checkpoint")],
    out_file: Annotated[Path | None, typer.Option("--out", help="FILE.gif or FILE.mp4 (default: "
                                                  "RUN_DIR/recording.gif, which the report shows)")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="episodes, one after another")] = 1,
    seed: Annotated[int | None, typer.Option(help="seed of the first episode (default: apart from training's)")]
    = None,
    checkpoint: CheckpointOpt = None,
    best: Annotated[bool, typer.Option(help="the best-evaluated weights (= --checkpoint best)")] = False,
    fps: Annotated[float | None, typer.Option(min=1.0, help="frames a second (default: the env's own pace)")]
    = None,
    max_steps: Annotated[int | None, typer.Option(min=1, help="stop each episode after this many steps")] = None,
    epsilon: Annotated[float | None, typer.Option(min=0.0, max=1.0, help="random actions this often (default: "
                                                  "the run's explore.eval_epsilon, 0 = greedy)")] = None,
) -> None:
    """Record episodes of a trained agent, acting as in its evaluations, as a GIF or an MP4 (any environment that
    renders rgb_array)."""
    from dqnlab.population.folder import is_population, not_a_run_folder

    if is_population(run_dir):
        _fail(f"dqnlab record plays one run: {not_a_run_folder(run_dir, 'record')}")
    _note_if_live(run_dir)
    from dqnlab.record import record_run

    try:
        rec = record_run(run_dir, out_file, episodes=episodes, seed=seed, best=best, fps=fps, max_steps=max_steps,
                         epsilon=epsilon, checkpoint=checkpoint)
    except _user_errors() as e:
        _fail(str(e))
    returns = ", ".join(f"{r:.1f}" for r in rec.returns)
    acting = "greedy" if rec.epsilon == 0 else f"epsilon {rec.epsilon:g}"
    out.print(f"recording: {escape(rec.path)} ({rec.frames} frames at {rec.fps:g} fps; return {returns}; "
              f"checkpoint {escape(str(rec.checkpoint))}, env step {rec.step if rec.step is not None else '?'}, "
              f"{acting})", highlight=False)


@app.command()
def play(
    game: Annotated[str, typer.Argument(help="what to play: qwop")],
    seed: Annotated[int | None, typer.Option(help="the episode seed")] = None,
    fps: Annotated[float, typer.Option(min=1.0, help="frames a second (12.5: real time)")] = 12.5,
) -> None:
    """Play an environment yourself: `dqnlab play qwop` runs the QWOP runner with the Q, W, O, P keys (R restarts,
    Esc quits), in a pygame window."""
    if game != "qwop":
        _fail(f"game = {game!r}: allowed is 'qwop'")
    try:
        from dqnlab.play import play_qwop
    except ImportError as e:
        _fail(f"dqnlab play needs pygame and Box2D: pip install 'dqnlab[box2d]' ({e})")
    try:
        log = play_qwop(seed=seed, fps=fps)
    except ImportError as e:
        _fail(f"dqnlab play needs pygame and Box2D: pip install 'dqnlab[box2d]' ({e})")
    best = max((a["distance"] for a in log.attempts), default=0.0)
    out.print(f"{len(log.attempts)} attempts, best {best:.1f} m", highlight=False)


@app.command()
def presets() -> None:
    """List the shipped presets, one line each."""
    from dqnlab.config import load_config, preset_names

    for name in preset_names():
        cfg = load_config(name)
        typer.echo(f"{name:<20} {cfg.env.id:<24} {cfg.description}".rstrip())


@app.command()
def envs(
    contains: Annotated[str, typer.Argument(help="only ids containing this text (case-insensitive)")] = "",
) -> None:
    """List the registered Gymnasium environment ids (a `*` marks a NumPy vector entry point: fast num_envs), with
    the ALE/... Atari ids where ale-py (the atari extra) is installed."""
    import gymnasium as gym

    from dqnlab.envs import register_ale  # registers dqnlab's own environments

    register_ale()

    for env_id, spec in sorted(gym.registry.items()):
        if contains.lower() in env_id.lower():
            typer.echo(f"{env_id}{' *' if spec.vector_entry_point else ''}")


@app.command()
def config(
    source: Annotated[str, typer.Argument(help="a preset name or a YAML file")],
    set_: SetOpt = None,
    seed: Annotated[int | None, typer.Option(help="the run's seed")] = None,
) -> None:
    """Print the resolved config of a preset or file, with overrides, as YAML (a starting point for your own). The
    env id is checked as `train` checks it. Trained from a file, a run goes to runs/<file stem>."""
    from dqnlab.config import dump_yaml, load_config

    try:
        cfg = load_config(source, set_ or [], seed)
        _check_env_id(cfg.env.id)
    except ConfigError as e:
        _fail(str(e))
    sys.stdout.write(dump_yaml(cfg))


def _print_summary(run_dir: Path, s: dict) -> None:
    def num(v, fmt=".1f"):
        return "-" if v is None else format(v, fmt)

    def scored(which: str) -> str:
        """The evaluation's score, where it is not its return (study 002's MountainCar score)."""
        score = s.get(f"{which}_eval_score")
        return "" if score in (None, s.get(f"{which}_eval_mean")) else f", score {num(score, '.2f')}"

    out.print(
        f"[bold]{s['status']}[/]: {escape(str(run_dir))}  ({escape(str(s['stop_reason']))})\n"
        f"  env steps {s['env_steps']}  episodes {s['episodes']}  wall {num(s['wall_s'])} s  "
        f"({num(s['steps_per_s'], '.0f')} steps/s)\n"
        f"  final eval: return {num(s['final_eval_mean'])}{scored('final')}"
        f"  best eval (by {s.get('stop_metric') or 'return'}): return {num(s['best_eval_mean'])}{scored('best')}"
        f"  solved at step {s['solved_at_step'] if s['solved_at_step'] is not None else '-'}",
        highlight=False,
    )
    if s["status"] == "interrupted":
        out.print(f"  continue with: dqnlab resume {escape(str(run_dir))}", highlight=False)
        raise typer.Exit(130)


def _print_population(pop) -> None:
    """A line per member, then the pooled summary (IQM of the final evaluations, steps to the threshold)."""
    from rich.table import Table

    table = Table(title=f"population {pop.run_dir} ({len(pop.members)} members)", title_justify="left")
    for col in ("member", "status", "env steps", "final eval", "best eval", "solved at", "wall s"):
        table.add_column(col, justify="left" if col in ("member", "status") else "right")
    for m in pop.members:
        s = m["summary"] or {}

        def num(v, fmt=".1f"):
            return "-" if v is None else format(v, fmt)

        table.add_row(Path(m["dir"]).name, str(m["status"]), str(s.get("env_steps", "-")),
                      num(s.get("final_eval_mean")), num(s.get("best_eval_mean")),
                      str(s.get("solved_at_step") if s.get("solved_at_step") is not None else "-"),
                      num(s.get("wall_s")))
    out.print(table)
    p = pop.pooled or {}
    final = p.get("final_eval_mean")
    if final:
        out.print(f"  final eval return: IQM {final['iqm']:.1f}  (95% bootstrap interval {final['ci_low']:.1f} to "
                  f"{final['ci_high']:.1f}{', few seeds: a range' if final['few'] else ''}), mean {final['mean']:.1f}",
                  highlight=False)
    if p.get("threshold") is not None:
        at = p.get("solved_at_step")
        reach = (f", median env steps to it {at['median']:.0f} ({at['min']}-{at['max']})" if at else "")
        out.print(f"  reached {p['threshold']:g}: {p.get('solved', 0)} of {p.get('members')}{reach}", highlight=False)
    for m in pop.members:
        if m.get("error"):
            out.print(f"  {escape(Path(m['dir']).name)}: {escape(m['error'])}", highlight=False)
    if any(m["status"] == "interrupted" for m in pop.members):
        out.print(f"  continue with: dqnlab resume {escape(str(pop.run_dir))}", highlight=False)
        raise typer.Exit(130)


def _exit_at_once(signum, frame) -> None:  # noqa: ARG001
    """A Ctrl-C while the process shuts down: leave now, with the interrupted exit code. Python's own handler
    would raise KeyboardInterrupt inside the interpreter's shutdown ('Exception ignored in: <module
    'threading'>') or die of the signal; the run's files are all written by then."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(128 + signum)


def main() -> None:
    global _gc_paused
    gc.disable()
    _gc_paused = True
    try:
        app()
    finally:
        signal.signal(signal.SIGINT, _exit_at_once)
        _imports_done()
        gc.collect()  # the garbage there is, finalised now; the shutdown then has nothing to walk
        gc.freeze()


if __name__ == "__main__":
    main()
