"""One line per QWOP run folder, from its evals.csv and metrics.csv: the numbers benchmarks/TUNING-qwop.md and the
"QWOP tuned preset" section of RESULTS.md quote.

    python benchmarks/qwop_runs.py runs/tune/A runs/tune/B ...
    python benchmarks/qwop_runs.py --noise 0.1 0.3 --episodes 20 [--best] runs/final/qwop
    python benchmarks/qwop_runs.py --blocks runs/final/qwop     # greedy race times per 100k env steps

With ``--noise``: the run's final (or ``--best``) greedy policy from starts perturbed by ``reset_noise`` (every
part's angular velocity uniform in +-noise rad/s), where training saw only the game's fixed start.

Columns: env steps and wall seconds (summary.json), the best greedy distance (m) and the step of the first
evaluation whose episodes all finished 100 m, the fastest greedy race time and its step, the share of
evaluations that finished, the last evaluation's distance and race time, and the training episodes that finished
(count, fastest race time). Race times are on the game's clock (physics time / 1.2, the clock of the human record
of 45.53 s); run folders from before ``game_time`` have their physics times converted.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from dqnlab.training.log import read_csv  # noqa: E402


def _f(value: str | None) -> float | None:
    return float(value) if value not in (None, "") else None


def _game_clock(row: dict, game_key: str, physics_key: str) -> float | None:
    """A race time on the game's clock: the row's own, or its physics time / 1.2 (an older run folder)."""
    game = _f(row.get(game_key))
    if game is not None:
        return game
    physics = _f(row.get(physics_key))
    return None if physics is None else physics / 1.2


def summarize(run_dir: Path) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text()) if (run_dir / "summary.json").exists() else {}
    evals = read_csv(run_dir / "evals.csv")
    episodes = read_csv(run_dir / "metrics.csv")
    finished = [e for e in evals if _f(e.get("finished")) == 1.0]
    timed = [e for e in evals if _game_clock(e, "finish_game_time", "finish_time") is not None]
    fastest = min(timed, key=lambda e: _game_clock(e, "finish_game_time", "finish_time")) if timed else None
    train_done = [r for r in episodes if r.get("finished") == "True"]
    train_times = [t for r in train_done if (t := _game_clock(r, "game_time", "time")) is not None]
    last = evals[-1] if evals else {}
    return {
        "run": run_dir.name,
        "env_steps": summary.get("env_steps"),
        "wall_s": summary.get("wall_s"),
        "best_distance": max((_f(e.get("distance_max")) or 0.0 for e in evals), default=None),
        "first_finish_step": int(finished[0]["step"]) if finished else None,
        "fastest_game_s": _game_clock(fastest, "finish_game_time", "finish_time") if fastest else None,
        "fastest_step": int(fastest["step"]) if fastest else None,
        "evals_finished": f"{len(finished)}/{len(evals)}",
        "final_distance": _f(last.get("distance_mean")),
        "final_game_s": _game_clock(last, "finish_game_time", "finish_time"),
        "train_finished": len(train_done),
        "train_fastest_game_s": min(train_times) if train_times else None,
    }


def blocks(run_dir: Path, size: int = 100_000) -> list[str]:
    """Greedy race times per block of ``size`` env steps, from evals.csv: evaluations that finished / all, the
    fastest and the median race time on the game's clock."""
    rows = ["| env steps | finished | fastest (s, game clock) | median (s, game clock) |", "|---|---|---|---|"]
    evals = read_csv(run_dir / "evals.csv")
    last = max((int(e["step"]) for e in evals), default=0)
    for a in range(0, last + 1, size):
        inside = [e for e in evals if a <= int(e["step"]) < a + size]
        if not inside:
            continue
        times = sorted(t for e in inside if (t := _game_clock(e, "finish_game_time", "finish_time")) is not None)
        median = f"{statistics.median(times):.1f}" if times else "-"
        rows.append(f"| {a // 1000}k-{(a + size) // 1000}k | {len(times)}/{len(inside)} | "
                    f"{f'{times[0]:.1f}' if times else '-'} | {median} |")
    return rows


def robustness(run_dir: Path, noises: list[float], episodes: int, best: bool) -> None:
    from dqnlab.training.evaluate import Evaluator, load_policy

    policy = load_policy(run_dir, best=best)
    print(f"{run_dir} ({'best' if best else 'final'} weights), {episodes} greedy episodes per row")
    print("| reset_noise | finished | fell | mean distance (m) | min distance (m) | fastest (s, game clock) | "
          "mean finish (s, game clock) |")
    print("|---|---|---|---|---|---|---|")
    for noise in noises:
        env = policy.config.env.model_copy(update={"kwargs": {**policy.config.env.kwargs, "reset_noise": noise}})
        evaluator = Evaluator(env, episodes)
        try:
            result = evaluator.run(policy, seed=12345)
        finally:
            evaluator.close()
        info = result.infos
        clock = info["game_time"] if "game_time" in info else [t / 1.2 for t in info["time"]]
        done = [t for t, f in zip(clock, info["finished"], strict=True) if f]
        mean_finish = f"{sum(done) / len(done):.1f}" if done else "-"
        print(f"| {noise:g} | {sum(info['finished'])}/{episodes} | {sum(info['fell'])}/{episodes} | "
              f"{sum(info['distance']) / episodes:.1f} | {min(info['distance']):.1f} | "
              f"{min(done) if done else float('nan'):.1f} | {mean_finish} |")


def main(argv: list[str]) -> None:
    if argv and argv[0] == "--blocks":
        for a in argv[1:]:
            print("\n".join(blocks(Path(a))))
        return
    if argv and argv[0] == "--noise":
        import argparse

        parser = argparse.ArgumentParser()
        parser.add_argument("--noise", type=float, nargs="+")
        parser.add_argument("--episodes", type=int, default=20)
        parser.add_argument("--best", action="store_true")
        parser.add_argument("run_dir", type=Path)
        args = parser.parse_args(argv)
        robustness(args.run_dir, args.noise, args.episodes, args.best)
        return
    rows = [summarize(Path(a)) for a in argv]
    cols = list(rows[0]) if rows else []
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        cells = [f"{v:.1f}" if isinstance(v, float) else ("-" if v is None else str(v)) for v in r.values()]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
