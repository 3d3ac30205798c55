"""Two Ctrl-Cs: the first stops the run with a checkpoint, a second one while the process shuts down leaves at
once, with exit code 130 and no traceback from the interpreter's shutdown."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")

# A non-daemon thread still running when main() returns keeps the interpreter in threading's shutdown (as a
# process pool's or a writer's thread can): Python's own SIGINT handler would raise KeyboardInterrupt there and
# print "Exception ignored in: <module 'threading'>".
CODE = """
import sys, threading, time
from dqnlab.cli import main
threading.Thread(target=time.sleep, args=(60,)).start()
sys.argv = ["dqnlab", "train", "cartpole", "--out", sys.argv[1], "--set", "train.stop_threshold=null",
            "--set", "train.stop_after_evals=null", "--set", "train.eval_every=0"]
main()
"""


def test_a_second_ctrl_c_during_shutdown_exits_cleanly(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.Popen([sys.executable, "-c", CODE, str(tmp_path / "r")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stderr.readline()
        while line and not line.startswith("step "):  # the progress line: the loop is running
            line = proc.stderr.readline()
        proc.send_signal(signal.SIGINT)  # the first: stop at the next step, with a checkpoint
        out = ""
        for line in proc.stdout:
            out += line
            if "continue with" in line:  # the run has stopped and said so: the process is shutting down
                break
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)  # the second, while the thread still holds up the shutdown
        rest, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "interrupted" in out and "continue with: dqnlab resume" in out
    assert "Exception ignored" not in err and "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert proc.returncode == 130
    assert (tmp_path / "r" / "checkpoints" / "latest.json").exists()
