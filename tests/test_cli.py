"""The command line's sharp edges: which checkpoint eval / record / resume use and say, eval's epsilon, config
errors before torch loads, env ids checked by `dqnlab config`, YAML tabs, the README's config-file sequence,
and what `dqnlab envs` lists."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import load_config
from dqnlab.training import checkpoint as ckpt
from dqnlab.training.run import run

SRC = str(Path(__file__).resolve().parents[1] / "src")
runner = CliRunner()
NO_STOP = ["train.stop_threshold=null", "train.stop_after_evals=null"]


def _python(code: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (SRC, os.environ.get("PYTHONPATH")) if p)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                          cwd=cwd)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A small CartPole run that keeps three checkpoints and evaluates (so it has best weights)."""
    folder = tmp_path_factory.mktemp("cli") / "r"
    run(load_config("cartpole", ["train.total_steps=1600", "train.eval_every=400", "train.eval_episodes=2",
                                 "train.checkpoint_every_episodes=10", "train.keep_checkpoints=3", *NO_STOP]),
        folder, progress=False)
    return folder


# ---------------------------------------------------------------- which checkpoint


def _eval_json(folder: Path, *args: str) -> dict:
    result = runner.invoke(app, ["eval", str(folder), "--episodes", "2", "--json", *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def test_eval_names_the_checkpoint_and_its_step(trained):
    steps = ckpt.available_steps(trained / "checkpoints")
    assert len(steps) == 3
    last = _eval_json(trained)
    assert last["step"] == steps[-1] and last["checkpoint"].endswith(f"step_{steps[-1]:010d}")
    assert _eval_json(trained, "--checkpoint", "last") == last
    older = _eval_json(trained, "--checkpoint", str(steps[0]))
    assert older["step"] == steps[0] and older["checkpoint"].endswith(f"step_{steps[0]:010d}")
    best = _eval_json(trained, "--checkpoint", "best")
    best_json = json.loads((trained / "checkpoints" / "best.json").read_text())
    assert best["step"] == best_json["step"] and best["checkpoint"].endswith("best.safetensors")
    assert _eval_json(trained, "--best") == best
    text = runner.invoke(app, ["eval", str(trained), "--episodes", "2", "--checkpoint", str(steps[0])]).output
    assert f"step_{steps[0]:010d} (env step {steps[0]}), greedy" in text


def test_a_step_that_is_not_kept_lists_the_steps_there_are(trained):
    steps = ckpt.available_steps(trained / "checkpoints")
    result = runner.invoke(app, ["eval", str(trained), "--checkpoint", "123"])
    assert result.exit_code == 2
    assert "no checkpoint at env step 123" in result.output
    assert ", ".join(map(str, steps)) in result.output
    for bad, words in (("soon", "allowed are an env step"), ("-5", "an env step is >= 0")):
        result = runner.invoke(app, ["eval", str(trained), "--checkpoint", bad])
        assert result.exit_code == 2 and words in result.output, result.output
    result = runner.invoke(app, ["eval", str(trained), "--best", "--checkpoint", str(steps[0])])
    assert result.exit_code == 2 and "two checkpoints" in result.output


def _acting(output: str) -> str:
    """How eval says it acted: the end of its first line (after the checkpoint and step)."""
    return output.splitlines()[0].rsplit("), ", 1)[1]


def test_eval_says_greedy_only_when_it_is(trained, tmp_path):
    assert _eval_json(trained)["epsilon"] == 0.0
    result = runner.invoke(app, ["eval", str(trained), "--episodes", "2", "--epsilon", "0.3"])
    assert result.exit_code == 0 and _acting(result.output).startswith("epsilon 0.3 ")
    assert _eval_json(trained, "--epsilon", "0.3")["epsilon"] == 0.3
    # a run whose evaluations act at explore.eval_epsilon (as the Atari presets do): eval acts so and says so
    eps_run = run(load_config("cartpole", ["train.total_steps=300", "train.eval_every=0", "explore.eval_epsilon=0.05",
                                           *NO_STOP]), tmp_path / "eps", progress=False).run_dir
    result = runner.invoke(app, ["eval", str(eps_run), "--episodes", "2"])
    assert result.exit_code == 0 and _acting(result.output).startswith("epsilon 0.05 ")
    assert _acting(runner.invoke(app, ["eval", str(eps_run), "--episodes", "2", "--epsilon", "0"]).output) == "greedy"
    result = runner.invoke(app, ["eval", str(eps_run), "--epsilon", "1.5"])
    assert result.exit_code == 2 and "--epsilon" in result.output


def test_record_picks_and_names_a_checkpoint(trained, tmp_path):
    steps = ckpt.available_steps(trained / "checkpoints")
    out = tmp_path / "rec.gif"
    result = runner.invoke(app, ["record", str(trained), "--out", str(out), "--max-steps", "5",
                                 "--checkpoint", str(steps[1])])
    assert result.exit_code == 0, result.output
    assert f"env step {steps[1]}" in result.output
    meta = json.loads(out.with_suffix(".gif.json").read_text())
    assert meta["step"] == steps[1] and meta["checkpoint"].endswith(f"step_{steps[1]:010d}")
    result = runner.invoke(app, ["record", str(trained), "--out", str(out), "--checkpoint", "7"])
    assert result.exit_code == 2 and "no checkpoint at env step 7" in result.output


def test_resume_says_where_it_continues_from(tmp_path):
    cfg = load_config("cartpole", ["train.total_steps=1200", "train.eval_every=0", *NO_STOP])
    first = run(cfg, tmp_path / "r", pause_at=600, progress=False)
    step = first.summary["env_steps"]
    result = runner.invoke(app, ["resume", str(tmp_path / "r"), "-q"])
    assert result.exit_code == 0, result.output
    assert f"resumed from {tmp_path / 'r' / 'checkpoints' / f'step_{step:010d}'} (env step {step})" in result.output
    assert "fresh episodes" not in result.output  # CartPole's vector env is snapshotted whole


# ---------------------------------------------------------------- config errors, early and in words


def test_a_bad_set_is_told_before_torch_is_imported():
    proc = _python(
        "import json, sys, time\n"
        "t0 = time.perf_counter()\n"
        "sys.argv = ['dqnlab', 'train', 'cartpole', '--set', 'agent.lr=abc']\n"
        "from dqnlab.cli import app\n"
        "try:\n"
        "    app()\n"
        "except SystemExit as e:\n"
        "    code = e.code\n"
        "print(json.dumps({'code': code, 'torch': 'torch' in sys.modules, 's': time.perf_counter() - t0}))\n")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["code"] == 2 and "agent.lr = 'abc'" in proc.stderr
    assert out["torch"] is False, "torch was imported before the config was checked"
    assert out["s"] < 10  # generous for a loaded 2-core machine; torch alone takes 2-3 s to import


def test_a_typo_in_the_env_id_is_told_before_torch_is_imported_too():
    proc = _python(
        "import json, sys\n"
        "sys.argv = ['dqnlab', 'train', 'cartpole', '--set', 'env.id=CartPol-v1']\n"
        "from dqnlab.cli import app\n"
        "try:\n"
        "    app()\n"
        "except SystemExit as e:\n"
        "    print(json.dumps({'code': e.code, 'torch': 'torch' in sys.modules}))\n")
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == {"code": 2, "torch": False}
    assert "CartPol-v1" in proc.stderr and "CartPole" in proc.stderr


def test_config_checks_the_env_id():
    result = runner.invoke(app, ["config", "cartpole", "--set", "env.id=CartPol-v1"])
    assert result.exit_code == 2
    assert "env.id = 'CartPol-v1'" in result.output and "Did you mean: `CartPole`" in result.output
    assert runner.invoke(app, ["config", "cartpole", "--set", "env.id=Acrobot-v1"]).exit_code == 0


def test_a_tab_in_a_yaml_file_names_the_file_the_line_and_the_rule(tmp_path):
    f = tmp_path / "tabbed.yaml"
    f.write_text("extends: cartpole\nagent:\n  lr: 0.001\n\tgamma: 0.9\n")
    for command in ("config", "train"):
        result = runner.invoke(app, [command, str(f)])
        assert result.exit_code == 2, result.output
        assert f"{f}, line 4" in result.output
        assert "YAML forbids tabs for indentation" in result.output
        assert "<unicode string>" not in result.output


def test_an_unimportable_env_module_is_a_clear_error():
    result = runner.invoke(app, ["config", "cartpole", "--set", "env.id=no_such_module_here:My-v0"])
    assert result.exit_code == 2 and "no_such_module_here" in result.output and "cannot be imported" in result.output


# ---------------------------------------------------------------- the README's own sequence


def test_readme_config_file_sequence_works_as_written(tmp_path, monkeypatch):
    """`dqnlab train cartpole`, then `dqnlab config cartpole --set agent.gamma=0.98 > my-run.yaml` and
    `dqnlab train my-run.yaml`: the file keeps `name: cartpole`, yet it trains into runs/my-run. (Budgets cut
    with --set so that the test is short; the commands are the README's.)"""
    monkeypatch.chdir(tmp_path)
    short = ["--set", "train.total_steps=300", "--set", "train.eval_every=0", "--set", "train.stop_threshold=null",
             "--set", "train.stop_after_evals=null", "-q"]
    assert runner.invoke(app, ["train", "cartpole", *short]).exit_code == 0
    assert (tmp_path / "runs" / "cartpole" / "summary.json").is_file()
    result = runner.invoke(app, ["config", "cartpole", "--set", "agent.gamma=0.98"])
    assert result.exit_code == 0
    (tmp_path / "my-run.yaml").write_text(result.stdout)
    assert "name: cartpole" in result.stdout
    result = runner.invoke(app, ["train", "my-run.yaml", *short])
    assert result.exit_code == 0, result.output
    assert "runs/my-run" in result.output
    stored = load_config(tmp_path / "runs" / "my-run" / "config.yaml")
    assert stored.agent.gamma == 0.98
    # the Python API's run("my-run.yaml") picks its folder the same way
    from dqnlab.config import default_run_dir

    assert default_run_dir("my-run.yaml", stored) == Path("runs") / "my-run"
    assert default_run_dir("cartpole", stored) == Path("runs") / "cartpole"
    assert default_run_dir(stored, stored) == Path("runs") / "cartpole"


# ---------------------------------------------------------------- dqnlab envs


def test_envs_lists_no_test_environment_and_the_atari_ids_where_ale_py_is():
    proc = _python("import sys\nsys.argv = ['dqnlab', 'envs', 'flaky']\nfrom dqnlab.cli import main\nmain()\n")
    assert proc.returncode == 0 and proc.stdout.strip() == "", proc.stdout
    proc = _python("import dqnlab, gymnasium\nprint(sorted(k for k in gymnasium.registry if 'test' in k))\n")
    assert proc.stdout.strip() == "[]"
    pytest.importorskip("ale_py")
    proc = _python("import sys\nsys.argv = ['dqnlab', 'envs', 'pong']\nfrom dqnlab.cli import main\nmain()\n")
    assert "ALE/Pong-v5" in proc.stdout.split()
