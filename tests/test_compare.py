"""`dqnlab compare`: a signal to the compare process alone stops its trials with a checkpoint, progress while
trials run, one trial state for `--list` and grid.json, and the table's statistics over seeds, by hand."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import dump_yaml
from dqnlab.experiments import load_grid
from dqnlab.experiments.runner import prepare, write_state
from dqnlab.experiments.table import table_axes, write_tables
from dqnlab.experiments.trial import marker_path
from dqnlab.report.html import write_report
from dqnlab.training.log import read_csv
from grid_files import TINY, grid_file


def grid_statuses(out: Path) -> dict[str, str]:
    return {t["id"]: t["status"] for t in json.loads((out / "grid.json").read_text())["trials"]}


def listed_statuses(path: Path, out: Path) -> dict[str, str]:
    result = CliRunner().invoke(app, ["compare", str(path), "--out", str(out), "--list"])
    assert result.exit_code == 0, result.output
    return {line.split()[0]: line.split()[1] for line in result.output.splitlines() if not line.endswith(str(out))}


# ---------------------------------------------------------------- signals and progress


@pytest.mark.slow
def test_sigint_to_the_compare_process_alone_stops_trials_with_checkpoints(tmp_path):
    """`kill -INT <pid of dqnlab compare>` (not its process group) stops the running trials after a checkpoint,
    exit 130; the same command again resumes them from those checkpoints and finishes the grid. Every trial in a
    process of its own (--fuse off); test_fuse.py does the same with populations."""
    path = grid_file(tmp_path, axes={"seed": [0, 1, 2]},
                     set={**TINY, "train.total_steps": 10000, "train.eval_every": 0})
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "dqnlab", "compare", str(path), "--out", str(out), "--workers", "2",
           "--no-report", "--fuse", "off"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # our own group
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("trials/*/checkpoints/latest.json"))) < 2:
        time.sleep(0.2)
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, text
    assert re.search(r"0/3 done, 2 running \(s0 [\d,-]+/10,000 steps, s1 [\d,-]+/10,000 steps\), 1 left", text), text
    assert "s0: interrupted after a checkpoint at env step" in text and "again to finish" in text
    statuses = grid_statuses(out)
    assert statuses == {"s0": "interrupted", "s1": "interrupted", "s2": "pending"}, text
    assert listed_statuses(path, out) == statuses
    assert not list((out / "running").iterdir())  # the workers took their markers with them
    for tid in ("s0", "s1"):
        summary = json.loads((out / "trials" / tid / "summary.json").read_text())
        latest = json.loads((out / "trials" / tid / "checkpoints" / "latest.json").read_text())
        assert summary["status"] == "interrupted" and 0 < summary["env_steps"] < 10000
        assert str(summary["env_steps"]) in json.dumps(latest)  # the checkpoint is of the step it stopped at
    again = subprocess.run([*cmd, "-q"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "running (" not in again.stdout and "[1/3]" not in again.stdout  # -q: the summary and table only
    assert "3 finished" in again.stdout
    summaries = {t: json.loads((out / "trials" / t / "summary.json").read_text()) for t in ("s0", "s1", "s2")}
    assert all(s["status"] == "finished" and s["env_steps"] >= 10000 for s in summaries.values())
    assert summaries["s0"]["resumes"] == 1 and summaries["s1"]["resumes"] == 1 and summaries["s2"]["resumes"] == 0
    assert grid_statuses(out) == listed_statuses(path, out) == {"s0": "finished", "s1": "finished",
                                                                "s2": "finished"}


def test_trials_of_a_killed_compare_process_stop_with_checkpoints(tmp_path):
    """A compare process killed outright (SIGKILL, no handler runs) leaves no trial training on unwatched: each
    worker sees it gone and stops its trial with a checkpoint."""
    path = grid_file(tmp_path, axes={"seed": [0, 1]}, set={**TINY, "train.total_steps": 50000, "train.eval_every": 0})
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "dqnlab", "compare", str(path), "--out", str(out), "--workers",
                             "2", "--no-report", "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("trials/*/checkpoints/latest.json"))) < 2:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.kill()
    proc.wait(timeout=30)

    def statuses() -> list[str]:
        return [json.loads((out / "trials" / t / "summary.json").read_text())["status"] for t in ("s0", "s1")]

    deadline = time.time() + 60
    while time.time() < deadline and statuses() != ["interrupted", "interrupted"]:
        time.sleep(0.2)
    assert statuses() == ["interrupted", "interrupted"]
    for t in ("s0", "s1"):
        steps = json.loads((out / "trials" / t / "summary.json").read_text())["env_steps"]
        assert 0 < steps < 50000 and (out / "trials" / t / "checkpoints" / f"step_{steps:010d}").is_dir()


def test_list_and_grid_json_agree_on_every_state(tmp_path):
    """finished (done.json), running (a live worker's marker), failed (failed.json), interrupted (started, no
    done.json), pending; a marker whose process is gone is not running."""
    path = grid_file(tmp_path, axes={"case": {k: {} for k in ("done", "running", "failed", "started", "stale",
                                                              "new")}})
    g = load_grid(path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "grid.yaml").write_text(g.text)  # a grid folder, as a first run leaves it
    by_id = {t.id: t for t in g.trials}
    folder = {k: out / by_id[k].folder for k in by_id}
    for k in ("done", "failed", "started", "stale"):
        folder[k].mkdir(parents=True)
    (folder["done"] / "done.json").write_text(json.dumps({"status": "finished", "summary": {}}))
    (folder["failed"] / "failed.json").write_text(json.dumps({"error": "boom", "attempts": 2}))
    (folder["started"] / "config.yaml").write_text(dump_yaml(by_id["started"].config))
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    for k, pid in (("running", os.getpid()), ("stale", gone.pid)):
        marker_path(out, k).parent.mkdir(parents=True, exist_ok=True)
        marker_path(out, k).write_text(json.dumps({"pid": pid, "host": socket.gethostname()}))
    write_state(g, out, prepare(g, out, overwrite=False), [])
    expected = {"done": "finished", "running": "running", "failed": "failed", "started": "interrupted",
                "stale": "pending", "new": "pending"}
    assert grid_statuses(out) == expected
    assert listed_statuses(path, out) == expected
    failed = next(t for t in json.loads((out / "grid.json").read_text())["trials"] if t["id"] == "failed")
    assert (failed["error"], failed["attempts"]) == ("boom", 2)  # a failure of an earlier invocation is kept


# ---------------------------------------------------------------- statistics over seeds


def fake_results(tmp_path: Path, axes: dict, scores: dict[str, float], table: dict | None = None) -> Path:
    """A grid folder whose trials in ``scores`` finished with those final scores (and returns); no training."""
    g = load_grid(grid_file(tmp_path, axes=axes, **({"table": table} if table else {})))
    out = tmp_path / "out"
    out.mkdir()
    (out / "grid.yaml").write_text(g.text)
    for t in g.trials:
        if t.id in scores:
            (out / t.folder).mkdir(parents=True)
            summary = {"final_eval_score": scores[t.id], "final_eval_mean": scores[t.id],
                       "final_eval_min": scores[t.id] - 1, "episodes": 10, "env_steps": 1000, "wall_s": 1.0,
                       "solved_at_step": None, "stop_reason": "total_steps"}
            (out / t.folder / "done.json").write_text(json.dumps({"status": "finished", "summary": summary}))
    write_state(g, out, prepare(g, out, overwrite=False), [])
    return out


def test_seed_only_grid_gives_one_pooled_row_with_marked_interval(tmp_path):
    out = fake_results(tmp_path, {"seed": [0, 1, 2]}, {"s0": 10.0, "s1": 20.0, "s2": 60.0})
    cells = write_tables(out)
    assert cells["rows"] == ["all"] and cells["cols"] == ["all"]
    c = cells["cells"][("all", "all")]
    # mean 30; deviations -20, -10, 30: squares 1400 over n - 1 = 2, so the sample std is sqrt(700)
    assert c["mean"] == 30.0 and c["std"] == pytest.approx(math.sqrt(700)) and c["iqm"] == 30.0
    assert (c["ci_low"], c["ci_high"]) == (10.0, 60.0) and c["n"] == 3 and c["few_seeds"]  # 3 seeds: [min, max]
    md = (out / "table.md").read_text()
    assert "| all | 30.00 ± 26.46 |" in md and "| s0 |" not in md
    assert "| all | 30.00 [10.00, 60.00]† (n = 3); 10 episodes, 1,000 steps |" in md
    assert "† fewer than 5 seeds" in md
    (row,) = read_csv(out / "table.csv")
    assert row["trials"] == "all" and row["all n"] == "3" and row["all few_seeds"] == "True"
    assert float(row["all std"]) == pytest.approx(26.457513, abs=1e-6)
    html = write_report(out).read_text()  # the report shows table.md, mark and footnote included
    assert "30.00 [10.00, 60.00]† (n = 3)" in html and "† fewer than 5 seeds" in html


def test_rows_are_the_non_seed_axes_and_five_seeds_are_not_marked(tmp_path):
    scores = {f"study2-a/s{k}": float(k + 1) for k in range(5)}  # 1..5
    scores |= {"study2-b/s0": 7.0, "study2-b/s1": 9.0}  # 3 of 5 not run
    out = fake_results(tmp_path, {"net.name": ["study2-a", "study2-b"], "seed": [0, 1, 2, 3, 4]}, scores)
    cells = write_tables(out)["cells"]
    a, b = cells[("study2-a", "all")], cells[("study2-b", "all")]
    assert a["mean"] == 3.0 and a["std"] == pytest.approx(math.sqrt(10 / 4)) and a["iqm"] == 3.0  # (2+3+4)/3
    assert not a["few_seeds"] and b["few_seeds"] and b["std"] == pytest.approx(math.sqrt(2))
    md = (out / "table.md").read_text()
    assert "| study2-a | 3.00 ± 1.58 |" in md and "| study2-b | 8.00 ± 1.41 (3 of 5 not run yet) |" in md
    assert re.search(r"\| study2-a \| 3\.00 \[[\d.]+, [\d.]+\] \(n = 5\);", md)  # no mark
    assert re.search(r"\| study2-b \| 8\.00 \[7\.00, 9\.00\]† \(n = 2\);", md)
    grid = json.loads((out / "grid.json").read_text())
    assert (grid["rows"], grid["cols"]) == ("net.name", None)  # the report's figures group as the table does
    rows = {r["net.name"]: r for r in read_csv(out / "table.csv")}
    assert (rows["study2-a"]["all n"], rows["study2-a"]["all few_seeds"]) == ("5", "False")
    assert (rows["study2-b"]["all n"], rows["study2-b"]["all finished"]) == ("2", "2")


def test_one_seed_shows_no_spread(tmp_path):
    out = fake_results(tmp_path, {"net.name": ["study2-a"], "seed": [0]}, {"study2-a/s0": 5.0})
    assert write_tables(out)["cells"][("study2-a", "all")]["std"] is None
    assert "| study2-a | 5.00 (one seed) |" in (out / "table.md").read_text()


@pytest.mark.parametrize("axes, rows, cols, expected", [
    (["seed"], None, None, ([], None)),
    (["seed", "net"], None, None, (["net"], None)),
    (["game", "net", "seed"], None, None, (["game"], "net")),
    (["game", "net", "lr", "seed"], None, None, (["game", "lr"], "net")),  # no axis but the seed is pooled
    (["game", "net", "seed"], "net", None, (["net"], "game")),
    (["game", "net", "lr", "seed"], "lr", "game", (["lr", "net"], "game")),
    (["net", "seed"], "seed", None, (["seed"], "net")),  # seeds as rows, when asked for
])
def test_table_axes(axes, rows, cols, expected):
    assert table_axes(axes, rows, cols) == expected
