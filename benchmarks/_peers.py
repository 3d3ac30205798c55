"""Shared by the benchmarks that race dqnlab against Stable-Baselines3: one run of each, evaluated the same way
(the same evaluator, seeds and cadence, the evaluation time left out of the clock), and the helpers to
summarise them. Each run is meant to be called in a fresh process (see ``run_in_subprocess``)."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_dqnlab(preset: str, seed: int, overrides: list[str]) -> dict:
    from dqnlab.config import load_config
    from dqnlab.training.log import read_csv
    from dqnlab.training.run import run

    cfg = load_config(preset, overrides, seed)
    with tempfile.TemporaryDirectory() as tmp:
        result = run(cfg, Path(tmp) / "run", progress=False)
        evals = [(int(r["step"]), float(r["train_wall_s"]), float(r["mean"]))
                 for r in read_csv(Path(tmp) / "run" / "evals.csv")]
    s = result.summary
    return {"evals": evals, "final_eval": s["final_eval_mean"], "env_steps": s["env_steps"],
            "train_wall_s": s["train_wall_s"], "threads": cfg.train.torch_threads}


def run_sb3(env_id: str, seed: int, hyper: dict, total_steps: int, eval_every: int, eval_episodes: int,
            stop_threshold: float | None = None, stop_after: int = 0, algo: str = "dqn",
            threads: int | None = None) -> dict:
    """SB3's DQN (or sb3-contrib's QR-DQN, ``algo="qrdqn"``) on ``env_id`` with ``hyper``; greedy evaluations by
    dqnlab's evaluator every ``eval_every`` steps. With ``stop_threshold``, it stops as dqnlab's preset does
    (``stop_after`` evaluations in a row). ``threads``: torch's intra-op threads (None: torch's default, one per
    core)."""
    import gymnasium as gym
    import torch

    if threads is not None:
        torch.set_num_threads(threads)
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    from dqnlab.config import EnvConfig
    from dqnlab.training.evaluate import Evaluator, eval_seed

    evaluator = Evaluator(EnvConfig(id=env_id), eval_episodes)

    class Eval(BaseCallback):
        def __init__(self):
            super().__init__()
            self.evals: list[tuple[int, float, float]] = []
            self.eval_s = 0.0
            self.t0 = time.perf_counter()
            self.streak = 0

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                t = time.perf_counter()
                train_s = t - self.t0 - self.eval_s
                res = evaluator.run(lambda obs: self.model.predict(obs, deterministic=True)[0],
                                    eval_seed(seed, len(self.evals)))
                self.eval_s += time.perf_counter() - t
                self.evals.append((self.num_timesteps, train_s, res.mean))
                if stop_threshold is not None:
                    self.streak = self.streak + 1 if res.mean >= stop_threshold else 0
                    return not (stop_after and self.streak >= stop_after)
            return True

    env = gym.make(env_id)
    if algo == "qrdqn":
        from sb3_contrib import QRDQN as Algo
    else:
        Algo = DQN
    model = Algo("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **hyper)
    cb = Eval()
    cb.t0 = time.perf_counter()
    model.learn(total_timesteps=total_steps, callback=cb)
    return {"evals": cb.evals, "final_eval": cb.evals[-1][2], "env_steps": model.num_timesteps,
            "train_wall_s": time.perf_counter() - cb.t0 - cb.eval_s, "threads": torch.get_num_threads()}


def run_in_subprocess(script: str, args: list[str]) -> dict:
    """Run ``script --one ...`` in a fresh process and read the JSON line it prints last."""
    proc = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(args)} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def first_solved(evals: list, threshold: float) -> tuple[int | None, float | None]:
    for step, wall, mean in evals:
        if mean >= threshold:
            return step, wall
    return None, None


def median(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def fmt(v, nd=0) -> str:
    if v is None:
        return "never"
    return f"{v:.{nd}f}" if nd else f"{v:,.0f}"


def ratio(a, b) -> str:
    return "-" if a is None or b is None else f"{a / b:.3f}"


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def race(script: str, game: str, solved: float, seeds: int, peer: str = "SB3", extra: list[str] = (),
         store: Path | None = None) -> tuple[list[str], dict]:
    """Run ``script --one LIB --game GAME --seed S [extra]`` for dqnlab and the peer, alternating, each in a fresh
    process (its wall time is the whole process's); returns the per-seed table's lines and the results by
    library. With ``store`` (a JSON-lines file), each finished run is appended to it and a (library, seed) it
    already holds is not run again: a race of hours can be spread over sessions or resumed."""
    kept = []
    if store is not None and store.exists():
        kept = [json.loads(line) for line in store.read_text().splitlines() if line.strip()]
    results: dict[str, list[dict]] = {"dqnlab": [], "sb3": []}
    for seed in range(seeds):
        for lib in ("dqnlab", "sb3"):
            done = [r for r in kept if r["lib"] == lib and r["seed"] == seed]
            if done:
                results[lib].append(done[-1])
                continue
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            r = run_in_subprocess(script, ["--one", lib, "--game", game, "--seed", str(seed), *extra])
            r["process_s"] = time.perf_counter() - t0
            r["seed"], r["lib"], r["load_before"] = seed, lib, round(load, 1)
            r["measured"] = time.strftime("%Y-%m-%d %H:%M")
            r["solved_step"], r["solved_s"] = first_solved(r["evals"], solved)
            results[lib].append(r)
            if store is not None:
                store.parent.mkdir(exist_ok=True)
                with store.open("a") as f:
                    f.write(json.dumps(r) + "\n")
            print(f"{game} {lib:7s} seed {seed}: first >= {solved:.0f} at step {r['solved_step']} "
                  f"({r['solved_s'] and round(r['solved_s'], 2)} s), final eval {r['final_eval']:.1f}, "
                  f"{r['env_steps']} steps in {r['train_wall_s']:.1f} s, process {r['process_s']:.1f} s",
                  flush=True)
    lines = [f"| library | seed | env steps to >= {solved:.0f} | seconds to it | final eval | env steps run | "
             "train seconds | process seconds | torch threads | load before | measured |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for lib, rs in results.items():
        for r in rs:
            lines.append(f"| {'dqnlab' if lib == 'dqnlab' else peer} | {r['seed']} | {fmt(r['solved_step'])} | "
                         f"{fmt(r['solved_s'], 2)} | {r['final_eval']:.1f} | {r['env_steps']} | "
                         f"{r['train_wall_s']:.1f} | {r['process_s']:.1f} | {r['threads']} | "
                         f"{r.get('load_before', '-')} | {r.get('measured', '-')} |")
    return lines, results


def medians_table(results: dict[str, list[dict]], seeds: int, peer: str = "SB3") -> list[str]:
    """The medians of ``race``'s results side by side, with the ratios dqnlab / peer."""
    med = {lib: (median([r["solved_step"] for r in rs]), median([r["solved_s"] for r in rs]),
                 median([r["final_eval"] for r in rs]), median([r["process_s"] for r in rs]))
           for lib, rs in results.items()}
    d, s = med["dqnlab"], med["sb3"]
    solved = {lib: sum(r["solved_step"] is not None for r in rs) for lib, rs in results.items()}
    return ["", f"| | dqnlab | {peer} | dqnlab / {peer} |", "|---|---|---|---|",
            f"| median env steps to solved | {fmt(d[0])} | {fmt(s[0])} | {ratio(d[0], s[0])} |",
            f"| median train seconds to solved | {fmt(d[1], 2)} | {fmt(s[1], 2)} | {ratio(d[1], s[1])} |",
            f"| median whole-process seconds | {d[3]:.1f} | {s[3]:.1f} | {ratio(d[3], s[3])} |",
            f"| median final eval | {d[2]:.1f} | {s[2]:.1f} | |",
            f"| seeds solved | {solved['dqnlab']}/{seeds} | {solved['sb3']}/{seeds} | |", ""]
