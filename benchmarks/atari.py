"""Atari numbers: the replay's bytes per stored transition and the resident memory of a full
1,000,000-transition buffer; learner updates per second of the Nature CNN at batch 32; env steps per second through
the preprocessing. Prints a table and writes it to benchmarks/RESULTS.md.

    .venv/bin/python benchmarks/atari.py [--capacity 1000000]     # the measurements above (~5 minutes)
    .venv/bin/python benchmarks/atari.py train [--steps 2000000] [--device cuda] [--out runs/bench-pong]
        # trains the atari-pong preset for a fixed budget and writes its score curve (CSV and PNG) and a
        # RESULTS.md section: made for a GPU machine; learning Pong on 2 CPU cores is not a goal
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

SECTION = "## Atari: single-frame replay memory, Nature CNN updates, preprocessing speed"
TRAIN_SECTION = "## Atari: `atari-pong` for a fixed budget"
FRAME = (84, 84)


def rss_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def _episode_stream(rng: np.random.Generator, steps: int, episode: int = 1000):
    """(obs, next_obs) stacks as FrameStackObservation gives them: episodes of ``episode`` steps, reset padding
    by the first frame; every frame distinct (a counter in its first bytes), like a real game's."""
    base = rng.integers(0, 256, (64, *FRAME), dtype=np.uint8)
    count = 0

    def frame() -> np.ndarray:
        nonlocal count
        f = base[count % 64].copy()
        f.reshape(-1)[:8] = np.frombuffer(np.int64(count).tobytes(), dtype=np.uint8)
        count += 1
        return f

    made = 0
    while made < steps:
        first = frame()
        stack = np.stack([first] * 4)
        for _ in range(min(episode, steps - made)):
            nxt = np.concatenate([stack[1:], frame()[None]])
            yield stack, nxt
            stack = nxt
            made += 1


def fill_child(capacity: int, frames: bool) -> None:
    """Run in a fresh process: fill a buffer to ``capacity`` and print its resident memory as JSON."""
    from dqnlab.replay import UniformReplay

    rng = np.random.default_rng(0)
    n = 1000  # transitions per add; the chunk arrays exist before the first measurement
    chunk_o = np.ones((n, 4, *FRAME), np.uint8)  # ones, not zeros: their pages are resident already
    chunk_n = np.ones((n, 4, *FRAME), np.uint8)
    zeros = (np.zeros(n, np.int64), np.zeros(n, np.float32), np.zeros(n, bool), np.zeros(n, bool))
    stream = _episode_stream(rng, capacity)
    next(_episode_stream(rng, 1))  # the generator's own arrays, made once
    before = rss_bytes()
    buf = UniformReplay(capacity, (4, *FRAME), np.uint8, 0.99, frames=frames, frame_window=2 * 9)
    t0 = time.perf_counter()
    for i, (obs, nxt) in enumerate(stream):
        chunk_o[i % n], chunk_n[i % n] = obs, nxt
        if i % n == n - 1:
            buf.add(chunk_o, zeros[0], zeros[1], chunk_n, zeros[2], zeros[3])
    fill_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    rng2 = np.random.default_rng(1)
    for _ in range(200):
        buf.sample(32, rng2)
    sample_us = (time.perf_counter() - t0) / 200 * 1e6
    print(json.dumps({"capacity": capacity, "frames": frames, "size": len(buf), "rss_bytes": rss_bytes() - before,
                      "allocated_bytes": buf.nbytes, "fill_s": fill_s, "sample_us": sample_us}))


def measure_fill(capacity: int, frames: bool) -> dict:
    out = subprocess.run([sys.executable, __file__, "_fill", str(capacity), str(int(frames))], check=True,
                         capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
    return json.loads(out.stdout.strip().splitlines()[-1])


def learner_updates_per_s(threads: int, batch: int = 32, updates: int = 60) -> float:
    import torch

    from dqnlab.agent.dqn import DQNAgent
    from dqnlab.config import load_config
    from dqnlab.replay import Batch

    torch.set_num_threads(threads)
    cfg = load_config("atari-pong", ["train.device=cpu"])
    agent = DQNAgent(cfg.agent, cfg.net, (4, *FRAME), 6, torch.device("cpu"))
    rng = np.random.default_rng(0)

    def batch_() -> Batch:
        return Batch(obs=rng.integers(0, 256, (batch, 4, *FRAME), dtype=np.uint8),
                     action=rng.integers(0, 6, batch), reward=rng.standard_normal(batch).astype(np.float32),
                     discount=np.full(batch, 0.99, np.float32), terminated=np.zeros(batch, bool),
                     next_obs=rng.integers(0, 256, (batch, 4, *FRAME), dtype=np.uint8),
                     weights=np.ones(batch, np.float32), indices=np.arange(batch))

    batches = [batch_() for _ in range(8)]
    for b in batches[:3]:
        agent.learn(b)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(updates):
            agent.learn(batches[i % 8])
        times.append(updates / (time.perf_counter() - t0))
    return float(np.median(times))


def env_steps_per_s(num_envs: int, steps: int) -> float:
    from dqnlab.config import load_config
    from dqnlab.envs import make_vec_env

    cfg = load_config("atari-pong", [f"env.num_envs={num_envs}"])
    envs = make_vec_env(cfg.env)
    rng = np.random.default_rng(0)
    envs.reset(seed=0)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(steps // num_envs):
            envs.step(rng.integers(0, 6, num_envs))
        runs.append((steps // num_envs) * num_envs / (time.perf_counter() - t0))
    envs.close()
    return float(np.median(runs))


def measure(capacity: int) -> None:
    load = os.getloadavg()[0]
    small = 20_000
    plain_small = measure_fill(small, frames=False)
    framed_small = measure_fill(small, frames=True)
    framed_big = measure_fill(capacity, frames=True)
    per = {name: r["rss_bytes"] / r["size"] for name, r in
           (("plain", plain_small), ("framed", framed_small), ("big", framed_big))}
    upd1, upd2 = learner_updates_per_s(1), learner_updates_per_s(2)
    env1, env8 = env_steps_per_s(1, 3000), env_steps_per_s(8, 4000)
    gib = 2**30
    lines = [SECTION, "", f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()} ({os.cpu_count()} CPUs); "
             f"`python benchmarks/atari.py --capacity {capacity}`. Resident memory (VmRSS) is measured in a fresh "
             "process before and after filling the buffer with 4x84x84 uint8 stacks as FrameStackObservation gives "
             "them (episodes of 1,000 steps, every frame distinct).", "",
             "| replay | transitions | resident memory | per transition | add (s, all) | sample 32 (us) |",
             "|---|---|---|---|---|---|",
             f"| both stacks stored (replay.frames=false) | {small:,} | {plain_small['rss_bytes'] / 2**20:,.0f} MiB "
             f"| {per['plain']:,.0f} B | {plain_small['fill_s']:.1f} | {plain_small['sample_us']:,.0f} |",
             f"| single frames (replay.frames, the default) | {small:,} | {framed_small['rss_bytes'] / 2**20:,.0f} "
             f"MiB | {per['framed']:,.0f} B | {framed_small['fill_s']:.1f} | {framed_small['sample_us']:,.0f} |",
             f"| single frames | {capacity:,} | {framed_big['rss_bytes'] / gib:.2f} GiB | {per['big']:,.0f} B | "
             f"{framed_big['fill_s']:.0f} | {framed_big['sample_us']:,.0f} |", "",
             f"A 1,000,000-transition buffer of single frames: {per['big'] * 1e6 / gib:.2f} GiB "
             f"({per['big'] * 1e6 / 1e9:.2f} GB) resident once full; storing both stacks would take "
             f"{per['plain'] * 1e6 / 1e9:.1f} GB ({per['plain'] / per['big']:.1f}x). One frame is 7,056 bytes.", "",
             "| learner (Nature CNN, batch 32, Double DQN, Adam) | updates/s |", "|---|---|",
             f"| 1 torch thread | {upd1:.1f} |", f"| 2 torch threads | {upd2:.1f} |", "",
             f"Load average when it started: {load:.1f} on {os.cpu_count()} CPUs. Two torch threads help only on "
             "an idle machine: with another job on the other core they wait on each other (dqnlab's default is "
             "train.torch_threads 1).", "",
             "| ALE/Pong-v5 through AtariPreprocessing + FrameStackObservation | env steps/s (4 frames each) |",
             "|---|---|", f"| 1 env | {env1:,.0f} |", f"| 8 envs (SyncVectorEnv) | {env8:,.0f} |", ""]
    publish(SECTION, "\n".join(lines))


def train(steps: int, device: str, out: Path) -> None:
    from dqnlab.config import load_config
    from dqnlab.report.html import write_report
    from dqnlab.training.log import read_csv
    from dqnlab.training.run import run

    cfg = load_config("atari-pong", [f"train.total_steps={steps}", f"train.device={device}",
                                     f"train.eval_every={max(1, steps // 20)}"])
    t0 = time.perf_counter()
    result = run(cfg, out, overwrite=True)
    wall = time.perf_counter() - t0
    write_report(out)
    evals = read_csv(out / "evals.csv")
    curve = out / "score_curve.csv"
    curve.write_text("env_step,greedy_mean\n" + "".join(f"{r['step']},{r['mean']}\n" for r in evals))
    s = result.summary
    lines = [TRAIN_SECTION, "", f"{time.strftime('%Y-%m-%d')}, device {device}: `python benchmarks/atari.py train "
             f"--steps {steps} --device {device}`; {s['env_steps']:,} env steps in {wall:,.0f} s "
             f"({s['env_steps'] / wall:,.0f} steps/s). Curve: {curve} and {out}/plots/.", "",
             "| env step | greedy mean (10 games) |", "|---|---|"]
    lines += [f"| {int(r['step']):,} | {float(r['mean']):.1f} |" for r in evals]
    lines += ["", f"Final {s.get('final_eval_mean')}, best {s.get('best_eval_mean')}.", ""]
    publish(TRAIN_SECTION, "\n".join(lines))


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "_fill":
        fill_child(int(sys.argv[2]), bool(int(sys.argv[3])))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="measure", choices=["measure", "train"])
    parser.add_argument("--capacity", type=int, default=1_000_000)
    parser.add_argument("--steps", type=int, default=2_000_000)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--out", type=Path, default=Path("runs/bench-atari-pong"))
    args = parser.parse_args()
    if args.what == "train":
        train(args.steps, args.device, args.out)
    else:
        measure(args.capacity)


if __name__ == "__main__":
    main()
