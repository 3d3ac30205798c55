"""``import dqnlab`` registers dqnlab's environments with Gymnasium and stays light: no torch, no Box2D."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _fresh_python(code: str) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_dqnlab_registers_envs_without_torch_or_box2d():
    out = _fresh_python(
        "import json, sys\n"
        "import dqnlab, gymnasium\n"
        "heavy = {m: m in sys.modules for m in ('torch', 'Box2D')}\n"
        "print(json.dumps({'heavy': heavy, 'qwop': 'dqnlab/QWOP-v0' in gymnasium.registry}))\n"
    )
    assert out == {"heavy": {"torch": False, "Box2D": False}, "qwop": True}


def test_import_dqnlab_then_make_qwop():
    pytest.importorskip("Box2D")
    out = _fresh_python(
        "import json\n"
        "import dqnlab, gymnasium\n"
        "env = gymnasium.make('dqnlab/QWOP-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(json.dumps({'shape': list(obs.shape), 'n': int(env.action_space.n), 'distance': 'distance' in info}))\n"
    )
    assert out == {"shape": [64], "n": 16, "distance": True}
