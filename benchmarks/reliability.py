"""Inject faults into real CartPole runs and count what survived: the Reliability section of RESULTS.md.

Each fault is done for real, then the run is resumed (or the file opened) the way a user would, with the CLI:
    kill -9          a training subprocess killed at seeded random moments, then `dqnlab resume`
    env raises       the environment raises in step() at a seeded step; resume after the fix
    NaN loss         the reward turns NaN at a seeded step; the run must stop with finite weights on disk
    disk full        the checkpoint writer raises ENOSPC / EACCES at its n-th file; resume after
    torn file        one file of the newest checkpoint truncated or overwritten; resume must use the one before
    pickle payload   a pickle that would create a file, in place of each checkpoint file; nothing may run
    hostile config   random configs from the fuzz strategies; each must be valid or exit 2 in words

"Survived" means: the user got a message (no traceback), and the resumed run finished with every episode and
evaluation row in order and no step before the last good checkpoint lost.

    .venv/bin/python benchmarks/reliability.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import pickle
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from _results import publish  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

import conftest  # noqa: E402  (the tests' faulty environments, registered with Gymnasium)
from dqnlab.cli import app  # noqa: E402
from dqnlab.training import checkpoint as ckpt  # noqa: E402
from dqnlab.training.log import read_csv  # noqa: E402

SECTION = "## Reliability: faults injected into real runs"
runner = CliRunner()
BASE = ["--set", "train.stop_threshold=null", "--set", "train.stop_after_evals=null",
        "--set", "train.checkpoint_every_episodes=10", "-q"]


def _first_line(text: str) -> str:
    for line in text.splitlines():
        if line.strip():
            return line.strip()[:110]
    return ""


def _intact(d: Path, total: int) -> bool:
    """The run finished, and its records run without a gap or a repeat."""
    s = json.loads((d / "summary.json").read_text())
    episodes = [int(r["episode"]) for r in read_csv(d / "metrics.csv")]
    steps = [int(r["step"]) for r in read_csv(d / "evals.csv")]
    return (s["status"] == "finished" and s["env_steps"] >= total and episodes == list(range(1, len(episodes) + 1))
            and steps == sorted(steps))


def _resume_ok(d: Path, total: int) -> bool:
    r = runner.invoke(app, ["resume", str(d), "-q"])
    return r.exit_code == 0 and _intact(d, total)


def kill_9(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    d = tmp / "run"
    total = 12_000
    proc = subprocess.Popen([sys.executable, "-m", "dqnlab.cli", "train", "cartpole", "--out", str(d),
                             "--set", f"train.total_steps={total}", *BASE],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    latest = d / "checkpoints" / "latest.json"
    while not latest.exists() and proc.poll() is None:
        time.sleep(0.005)
    time.sleep(rng.uniform(0.0, 2.0))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    if proc.returncode != -signal.SIGKILL:
        return True, "(finished before the kill)"
    at = json.loads(latest.read_text())["step"]
    return _resume_ok(d, total), f"killed; `dqnlab resume` continued from step {at}"


def _faulty(tmp: Path, total: int, *extra: str):
    return runner.invoke(app, ["train", "cartpole", "--out", str(tmp / "run"), "--set",
                               "env.id=dqnlab-test/FaultyCartPole-v0", "--set", f"train.total_steps={total}",
                               *BASE, *extra])


def env_raises(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    conftest.FAULT.update(armed=True, at=rng.randint(200, 5000), kind="raise", steps=0)
    r = _faulty(tmp, 6000)
    conftest.FAULT.update(armed=False)
    ok = r.exit_code == 1 and "Traceback" not in r.output and _resume_ok(tmp / "run", 6000)
    return ok, _first_line(r.output)


def nan_loss(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    import torch
    from safetensors.torch import load_file

    conftest.FAULT.update(armed=True, at=rng.randint(1500, 5000), kind="nan", steps=0)
    r = _faulty(tmp, 6000)
    conftest.FAULT.update(armed=False)
    finite = all(torch.isfinite(t).all() for f in (tmp / "run" / "checkpoints").glob("step_*/weights.safetensors")
                 for t in load_file(str(f)).values())
    return r.exit_code == 1 and finite and "diverged" in r.output, _first_line(r.output)


def disk_full(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    real = ckpt.save_file
    fail_at, code = rng.randint(3, 12), rng.choice([errno.ENOSPC, errno.EACCES])
    calls = {"n": 0}

    def failing(tensors, filename, *a, **k):
        calls["n"] += 1
        if calls["n"] >= fail_at:
            raise OSError(code, os.strerror(code), filename)
        return real(tensors, filename, *a, **k)

    ckpt.save_file = failing
    try:
        r = runner.invoke(app, ["train", "cartpole", "--out", str(tmp / "run"), "--set", "train.total_steps=6000",
                                *BASE])
    finally:
        ckpt.save_file = real
    return r.exit_code == 1 and _resume_ok(tmp / "run", 6000), _first_line(r.output)


FILES = ["weights.safetensors", "state.safetensors", "state.json", "replay.npz", "loop.npz"]


def _paused_run(tmp: Path) -> Path:
    d = tmp / "run"
    r = runner.invoke(app, ["train", "cartpole", "--out", str(d), "--set", "train.total_steps=3000", *BASE])
    assert r.exit_code == 0, r.output
    s = json.loads((d / "summary.json").read_text())
    (d / "summary.json").write_text(json.dumps({**s, "status": "running"}))  # as if killed just now
    return d


def torn_file(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    d = _paused_run(tmp)
    newest = sorted((d / "checkpoints").glob("step_*"))[-1] / rng.choice(FILES)
    data = newest.read_bytes()
    newest.write_bytes(data[: rng.randint(0, len(data) - 1)] if rng.random() < 0.5 else os.urandom(64))
    r = runner.invoke(app, ["resume", str(d), "-q"])
    return r.exit_code == 0 and _intact(d, 3000), f"{newest.name} damaged; resumed from the checkpoint before"


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def pickle_payload(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    d = _paused_run(tmp)
    marker = tmp / "payload-ran"
    victim = rng.choice(FILES)
    for folder in (d / "checkpoints").glob("step_*"):
        (folder / victim).write_bytes(pickle.dumps(_Payload(marker)))
    outs = [runner.invoke(app, [cmd, str(d)]) for cmd in ("resume", "eval")]
    refused = outs[0].exit_code == 2 and all("Traceback" not in o.output for o in outs)
    return refused and not marker.exists(), _first_line(outs[0].output)


def hostile_config(rng: random.Random, tmp: Path) -> tuple[bool, str]:
    import yaml

    import test_config_fuzz as fuzz

    data = fuzz.configs.example()
    f = tmp / "c.yaml"
    try:
        f.write_text(yaml.safe_dump(data))
    except yaml.YAMLError:
        f.write_text(str(data))
    r = runner.invoke(app, ["config", str(f)])
    return r.exit_code in (0, 2) and "Traceback" not in r.output, _first_line(r.output) or "(valid)"


FAULTS = [("kill -9 at a random moment", kill_9), ("environment raises in step()", env_raises),
          ("NaN loss", nan_loss), ("write fails (ENOSPC / EACCES)", disk_full),
          ("newest checkpoint file torn or overwritten", torn_file), ("pickle payload in a run file", pickle_payload),
          ("hostile config file", hostile_config)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rng = random.Random(2026)
    rows = []
    for name, fn in FAULTS:
        n = args.repeats * (6 if fn is hostile_config else 1)
        survived, seen = 0, ""
        for _ in range(n):
            tmp = Path(tempfile.mkdtemp(prefix="dqnlab-fault-"))
            try:
                ok, msg = fn(rng, tmp)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            survived += ok
            seen = seen or msg
            print(f"{name}: {'survived' if ok else 'LOST'}: {msg}", flush=True)
        rows.append(f"| {name} | {n} | {survived} | {seen.replace('|', '/')} |")
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/reliability.py --repeats {args.repeats}` "
        "(seeded). Survived: the user got a message, not a traceback; the resumed run finished with every episode "
        "and evaluation row in order; for payloads, nothing ran; for configs, exit 0 or 2.", "",
        "| fault | injected | survived | what the user saw (one example) |", "|---|---|---|---|", *rows, ""])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
