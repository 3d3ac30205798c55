"""The ``dqnlab`` command. The only place that parses arguments; it calls the library and turns its errors into
clear messages and exit codes (2: a config, folder or checkpoint the command cannot use)."""

from __future__ import annotations

import json
import sys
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
    help="dqnlab: train, evaluate and resume deep Q-learning agents. Run `dqnlab COMMAND --help` for details.",
)
out = Console()
err = Console(stderr=True)

SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", "-s", help="override a config field: section.key=value (repeatable), e.g. agent.lr=1e-3"),
]


def _fail(message: str, code: int = 2) -> None:
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, markup=True, soft_wrap=True)
    raise typer.Exit(code)


def _user_errors():
    from dqnlab.errors import RunFolderError
    from dqnlab.train.checkpoint import CheckpointError

    return (ConfigError, CheckpointError, RunFolderError)


def _training(start):
    """Run ``start()`` (a training or resume), turning its errors into messages and exit codes."""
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
    out_dir: Annotated[Path | None, typer.Option("--out", help="run folder (default runs/<name>)")] = None,
    set_: SetOpt = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing run folder")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line")] = False,
) -> None:
    """Train an agent from a preset or a YAML config, into a run folder."""
    from dqnlab.config import load_config
    from dqnlab.train.loop import run

    result = _training(lambda: run(load_config(config, set_ or [], seed), out_dir, progress=not quiet,
                                   overwrite=overwrite))
    _print_summary(result.run_dir, result.summary)


@app.command()
def resume(
    run_dir: Annotated[Path, typer.Argument(help="a run folder with a checkpoint")],
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress line")] = False,
) -> None:
    """Continue an interrupted run from its newest checkpoint to its configured end."""
    from dqnlab.train.loop import resume as _resume

    result = _training(lambda: _resume(run_dir, progress=not quiet))
    if result.note:
        out.print(f"{escape(str(run_dir))}: {result.note}", highlight=False)
    _print_summary(result.run_dir, result.summary)


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="a run folder with a checkpoint")],
    episodes: Annotated[int, typer.Option(min=1, help="greedy episodes")] = 10,
    seed: Annotated[int | None, typer.Option(help="seed of the first episode (default: apart from training's)")]
    = None,
    best: Annotated[bool, typer.Option(help="the best-evaluated weights instead of the last")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Evaluate a trained run greedily: mean, std, min and max of the returns (and study 002's score, on
    MountainCar-v0)."""
    from dqnlab.train.evaluate import evaluate_run

    try:
        result = evaluate_run(run_dir, episodes=episodes, seed=seed, best=best)
    except _user_errors() as e:
        _fail(str(e))
    d = result.as_dict()
    if as_json:
        sys.stdout.write(json.dumps(d) + "\n")
        return
    out.print(
        f"{escape(str(run_dir))}: {d['episodes']} episodes  mean {d['mean_return']:.2f}  std {d['std_return']:.2f}  "
        f"min {d['min_return']:.2f}  max {d['max_return']:.2f}"
        + (f"  score {d['mean_score']:.2f}" if d["scores"] != d["returns"] else ""),
        highlight=False, soft_wrap=True,
    )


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
    """List the registered Gymnasium environment ids (a `*` marks a NumPy vector entry point: fast num_envs)."""
    import gymnasium as gym

    import dqnlab.envs  # noqa: F401  (registers dqnlab's own environments, where there are any)

    for env_id, spec in sorted(gym.registry.items()):
        if contains.lower() in env_id.lower():
            typer.echo(f"{env_id}{' *' if spec.vector_entry_point else ''}")


@app.command()
def config(
    source: Annotated[str, typer.Argument(help="a preset name or a YAML file")],
    set_: SetOpt = None,
    seed: Annotated[int | None, typer.Option(help="the run's seed")] = None,
) -> None:
    """Print the resolved config of a preset or file, with overrides, as YAML (a starting point for your own)."""
    from dqnlab.config import dump_yaml, load_config

    try:
        sys.stdout.write(dump_yaml(load_config(source, set_ or [], seed)))
    except ConfigError as e:
        _fail(str(e))


def _print_summary(run_dir: Path, s: dict) -> None:
    def num(v, fmt=".1f"):
        return "-" if v is None else format(v, fmt)

    out.print(
        f"[bold]{s['status']}[/]: {escape(str(run_dir))}  ({escape(str(s['stop_reason']))})\n"
        f"  env steps {s['env_steps']}  episodes {s['episodes']}  wall {num(s['wall_s'])} s  "
        f"({num(s['steps_per_s'], '.0f')} steps/s)\n"
        f"  final eval {num(s['final_eval_mean'])}"
        + (f" (score {num(s['final_eval_score'], '.2f')})"
           if s.get("final_eval_score") not in (None, s["final_eval_mean"]) else "")
        + f"  best eval {num(s['best_eval_mean'])}  "
        f"solved at step {s['solved_at_step'] if s['solved_at_step'] is not None else '-'}",
        highlight=False,
    )
    if s["status"] == "interrupted":
        out.print(f"  continue with: dqnlab resume {escape(str(run_dir))}", highlight=False)
        raise typer.Exit(130)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
