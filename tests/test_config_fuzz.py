"""Random and hostile configs never end in a traceback: each is a valid config or a ConfigError in words."""

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError, RunConfig, _read_yaml, validate
from dqnlab.envs import check_env

runner = CliRunner()

SECTIONS = {name: list(f.annotation.model_fields) for name, f in RunConfig.model_fields.items()
            if hasattr(f.annotation, "model_fields")}
KEYS = [k for fields in SECTIONS.values() for k in fields] + list(SECTIONS) + ["seed", "name", "extends", "x"]

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(["CartPole-v1", "Pendulum-v1", "adam", "mse", "linear", "cpu", "1e-3", "[64, 64]", ""]),
)
junk = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=6), inner, max_size=4)),
    max_leaves=20)
section = st.dictionaries(st.sampled_from(KEYS), junk, max_size=6)
configs = st.one_of(
    st.dictionaries(st.sampled_from([*SECTIONS, "seed", "name", "extends", "bogus"]), section | junk, max_size=6),
    junk,
)


def _valid_or_config_error(data) -> None:
    try:
        cfg = validate(data)
    except ConfigError as err:
        assert str(err)
        return
    try:  # a config that validates must also build its environment, or say why not
        check_env(cfg.env)
    except ConfigError as err:
        assert str(err)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(configs)
def test_random_configs_are_valid_or_rejected_in_words(data):
    _valid_or_config_error(data)


@settings(max_examples=150, deadline=None)
@given(configs)
def test_random_yaml_files_are_valid_or_rejected_in_words(data):
    try:
        text = yaml.safe_dump(data)
    except yaml.YAMLError:
        return
    try:
        parsed = _read_yaml(text, "fuzz.yaml")
    except ConfigError:
        return
    _valid_or_config_error(parsed)


HOSTILE = ["", "\n", "42", "[1, 2]", "null", "'text'", "agent: [", "agent: {gamma: }", "agent:\n  - 1\n",
           "a: " * 50 + "1", "[" * 500 + "]" * 500, "{" * 300 + "}" * 300, "agent: !!python/object:os.system x",
           "agent: &a [*a]", "seed: 99999999999999999999999", "seed: -1", "env: {num_envs: 1e9}",
           "replay: {capacity: 10, batch_size: 11}", "extends: [cartpole]", "extends: no-such-preset",
           "env: {id: CartPole-v1, kwargs: {render_mode: 7}}", "\x00\x01\x02", "agent:\n\tgamma: 1"]


def test_hostile_files_exit_0_or_2_without_a_traceback(tmp_path):
    for i, text in enumerate(HOSTILE):
        f = tmp_path / f"h{i}.yaml"
        f.write_text(text)
        result = runner.invoke(app, ["config", str(f)])
        assert result.exit_code in (0, 2), (text, result.output, result.exception)
        assert "Traceback" not in result.output, text
