import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError, load_config, parse_override, preset_names

runner = CliRunner()


def _train(*args: str, tmp_path):
    return runner.invoke(app, ["train", *args, "--out", str(tmp_path / "run"), "-q"])


def test_presets_include_cartpole():
    assert "cartpole" in preset_names()
    cfg = load_config("cartpole")
    assert cfg.env.id == "CartPole-v1" and cfg.name == "cartpole"


def test_overrides_parse_to_field_types():
    cfg = load_config("cartpole", ["agent.lr=1e-3", "replay.capacity=1000", "net.hidden=[32, 16]",
                                   "agent.double=false", "train.stop_threshold=null", "train.stop_after_evals=null"])
    assert cfg.agent.lr == pytest.approx(1e-3) and isinstance(cfg.agent.lr, float)
    assert cfg.replay.capacity == 1000 and cfg.net.hidden == [32, 16]
    assert cfg.agent.double is False and cfg.train.stop_threshold is None


def test_parse_override_shapes():
    assert parse_override("agent.gamma=0.9") == (["agent", "gamma"], 0.9)
    with pytest.raises(ConfigError, match="section.key=value"):
        parse_override("agent.gamma")


@pytest.mark.parametrize(
    "override, words",
    [
        ("agent.gama=0.9", ["unknown key 'agent.gama'", "gamma"]),
        ("agent.lr=fast", ["agent.lr", "'fast'", "number"]),
        ("agent.gamma=1.5", ["agent.gamma", "1.5", "less than or equal to 1"]),
        ("agent.gamma=-0.1", ["agent.gamma", "greater than or equal to 0"]),
        ("agent.lr=0", ["agent.lr", "greater than 0"]),
        ("agent.lr=-1e-3", ["agent.lr", "greater than 0"]),
        ("replay.capacity=32", ["replay.batch_size (64)", "replay.capacity (32)"]),
        ("agent.loss=l1", ["agent.loss", "'l1'", "'mse' or 'huber'"]),
        ("bogus.key=1", ["unknown key 'bogus'"]),
        ("env.id=NoSuchEnv-v9", ["env.id", "NoSuchEnv-v9", "unknown environment"]),
        ("env.id=Pendulum-v1", ["env.id", "Pendulum-v1", "discrete"]),
    ],
)
def test_bad_config_exits_2_naming_the_field(override, words, tmp_path):
    result = _train("cartpole", "--set", override, tmp_path=tmp_path)
    assert result.exit_code == 2, result.output
    for w in words:
        assert w in result.output
    assert not (tmp_path / "run").exists(), "nothing may be written for a rejected config"


def test_unknown_preset_lists_presets(tmp_path):
    result = _train("no-such-preset", tmp_path=tmp_path)
    assert result.exit_code == 2
    assert "unknown preset 'no-such-preset'" in result.output and "cartpole" in result.output


def test_yaml_file_with_extends(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("extends: cartpole\nname: mine\nagent:\n  gamma: 0.9\n")
    cfg = load_config(f)
    assert cfg.name == "mine" and cfg.agent.gamma == 0.9 and cfg.env.id == "CartPole-v1"


@pytest.mark.parametrize("text, words", [("- a\n- b\n", "mapping"), ("agent: [1\n", "not valid YAML"),
                                         ("agent:\n  gamma: high\n", "agent.gamma")])
def test_bad_yaml_files(tmp_path, text, words):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    result = _train(str(f), tmp_path=tmp_path)
    assert result.exit_code == 2 and words in result.output


@pytest.mark.parametrize("kind", ["config", "grid", "claims", "space"])
def test_every_yaml_reader_places_a_syntax_error(tmp_path, kind):
    """Configs, grids, claims files and search spaces read YAML alike: a syntax error names the file, the line and
    the column, shows the line, and hints at the tab that YAML forbids in indentation."""
    from dqnlab.experiments.grid import load_grid
    from dqnlab.studies.schema import load_claims
    from dqnlab.tune.space import read_space

    f = tmp_path / f"{kind}.yaml"
    f.write_text("name: x\nagent:\n\tgamma: 0.9\n")
    read = {"config": load_config, "grid": load_grid, "claims": load_claims, "space": read_space}[kind]
    with pytest.raises(ConfigError) as err:
        read(str(f))
    text = str(err.value)
    assert f"{kind}.yaml" in text and "line 3, column 1: not valid YAML" in text, text
    assert "indent with spaces" in text and "\tgamma: 0.9" in text, text


def test_missing_yaml_file(tmp_path):
    result = _train(str(tmp_path / "absent.yaml"), tmp_path=tmp_path)
    assert result.exit_code == 2 and "does not exist" in result.output


def test_presets_command_lists_one_line_each():
    result = runner.invoke(app, ["presets"])
    assert result.exit_code == 0
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == len(preset_names()) and lines[0].startswith(preset_names()[0])


def test_every_preset_validates():
    for name in preset_names():
        load_config(name)


def test_console_script_exit_code(tmp_path):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    exe = shutil.which("dqnlab") or str(Path(sys.executable).with_name("dqnlab"))
    proc = subprocess.run([exe, "train", "cartpole", "--set", "agent.gamma=2", "--out", str(tmp_path / "r")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "agent.gamma" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "r").exists()


def test_envs_command_lists_ids():
    result = runner.invoke(app, ["envs", "cartpole"])
    assert result.exit_code == 0
    assert "CartPole-v1 *" in result.output.splitlines()


def test_readme_documents_every_config_field():
    from pathlib import Path

    from pydantic import BaseModel

    from dqnlab.config import RunConfig

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    missing = []
    for name, field in RunConfig.model_fields.items():
        sub = field.annotation
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            missing += [f"{name}.{f}" for f in sub.model_fields if f"`{name}.{f}`" not in readme]
        elif f"`{name}`" not in readme:
            missing.append(name)
    assert not missing, f"README's config table lacks: {missing}"


def test_env_with_a_missing_dependency_is_a_clear_error(tmp_path, monkeypatch):
    import gymnasium as gym

    def creator(**kwargs):
        raise gym.error.DependencyNotInstalled('Box2D is not installed: pip install "gymnasium[box2d]"')

    monkeypatch.setitem(gym.registry, "dqnlab-test/NeedsBox2D-v0",
                        gym.envs.registration.EnvSpec("dqnlab-test/NeedsBox2D-v0", entry_point=creator))
    result = _train("cartpole", "--set", "env.id=dqnlab-test/NeedsBox2D-v0", tmp_path=tmp_path)
    assert result.exit_code == 2 and "env.id" in result.output
    assert 'not installed: pip install "gymnasium[box2d]"' in result.output  # printed as is, not as markup


def test_cuda_without_a_gpu_is_a_config_error(tmp_path):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU: train.device=cuda is valid here")
    result = _train("cartpole", "--set", "train.device=cuda", tmp_path=tmp_path)
    assert result.exit_code == 2 and "train.device" in result.output and "'cpu'" in result.output


def test_readme_presets_table_names_every_shipped_preset():
    from pathlib import Path

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    section = readme.split("\n## Presets\n", 1)[1].split("\n## ", 1)[0]
    missing = [name for name in preset_names() if f"`{name}`" not in section]
    assert not missing, f"README's presets table lacks: {missing}"
