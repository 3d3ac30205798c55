"""A population folder as the report, ``dqnlab eval`` / ``record`` and the Python API meet it.

The populations are trained on the reference agent (``population_reference.LoopedAgents``, as in
``test_population.py``): a few seconds each, with real run folders for every member."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import dqnlab
from dqnlab.cli import app
from dqnlab.config import ConfigError, load_config
from dqnlab.population import run as prun
from dqnlab.population.members import with_seeds
from dqnlab.report import plots
from dqnlab.report.html import write_report
from dqnlab.report.stats import summarize
from dqnlab.training.checkpoint import CheckpointError
from dqnlab.training.evaluate import evaluate_run
from dqnlab_test_envs import FLAKY
from population_reference import LoopedAgents
from test_population import SMALL
from test_report import browser_image_count

runner = CliRunner()


@pytest.fixture
def looped(monkeypatch):
    monkeypatch.setattr(prun, "AGENT", [LoopedAgents])


@pytest.fixture(scope="module")
def pop(tmp_path_factory):
    """Four members (so that their IQM is not their mean): seeds 0 to 2, and seed 3 with another learning rate."""
    folder = tmp_path_factory.mktemp("pop") / "cp"
    cfg = load_config("cartpole", SMALL)
    cfgs = with_seeds(cfg, [0, 1, 2, 3])
    cfgs[3] = cfgs[3].model_copy(update={"agent": cfgs[3].agent.model_copy(update={"lr": 0.01})})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(prun, "AGENT", [LoopedAgents])
        prun.train_population(cfgs, folder, progress=False)
    return folder


MEMBERS = ("seed_0", "seed_1", "seed_2", "seed_3")


def summaries(folder, names=MEMBERS):
    return [json.loads((folder / n / "summary.json").read_text()) for n in names]


def embedded_pngs(html: str) -> list[bytes]:
    import base64

    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)]


# ---------------------------------------------------------------- report


def test_report_has_each_member_and_the_pooled_numbers(pop):
    for own in pop.glob("seed_*/report.html"):  # left by another test on this module's folder
        own.unlink()
    html = write_report(pop).read_text()
    s = summaries(pop)
    rows = re.findall(r"<tr><td>(seed_\d)</td>(.*?)</tr>", html)
    assert [name for name, _ in rows] == list(MEMBERS)
    for (_, row), summary in zip(rows, s, strict=True):
        assert f'<td class="num">{summary["env_steps"]}</td>' in row
        assert f'<td class="num">{summary["final_eval_mean"]:.6g}</td>' in row
        assert "finished" in row
    assert "<th>agent.lr</th>" in html and '<td class="num">0.01</td>' in rows[3][1]  # the setting that differs
    finals = summarize([x["final_eval_mean"] for x in s])
    assert finals["iqm"] != finals["mean"]
    assert f"{finals['iqm']:.2f} (95% bootstrap interval {finals['ci_low']:.2f} to {finals['ci_high']:.2f}" in html
    solved = [x["solved_at_step"] for x in s if x["solved_at_step"] is not None]
    assert f"reached the threshold 475</td><td>{len(solved)} of 4 members" in html
    if solved:
        assert f"median {np.median(solved):.0f} (range {min(solved)} to {max(solved)})" in html
    pngs = embedded_pngs(html)
    assert len(pngs) == 2 and all(p[:8] == b"\x89PNG\r\n\x1a\n" and len(p) > 5000 for p in pngs)
    assert not re.search(r'(src|href)="(https?:)?//', html)  # self-contained: nothing fetched
    assert "<a href" not in html  # no member reports yet, so no links


def test_trial_reports_writes_and_links_each_members_report(pop):
    html = write_report(pop, trial_reports=True).read_text()
    for name in MEMBERS:
        assert (pop / name / "report.html").is_file()
        assert f'<a href="{name}/report.html">report</a>' in html


def test_population_report_shows_every_image_in_chromium(pop, tmp_path):
    report = write_report(pop)
    n = len(re.findall(r"<img\b", report.read_text()))
    assert n == 2 and browser_image_count(report, tmp_path / "profile") == (n, n)


def test_report_shows_a_member_that_failed(looped, tmp_path):
    marker = tmp_path / "failed-once"
    cfg = load_config("cartpole", [*SMALL, f"env.id={FLAKY}", "env.kwargs={at_step: 150, once_file: "
                                   f"'{marker}'}}", "env.vectorization=sync"])
    prun.train_population(with_seeds(cfg, [0, 1]), tmp_path / "pop", progress=False)
    html = write_report(tmp_path / "pop").read_text()
    assert "<h2>Failures</h2>" in html and "FlakyCartPole fails" in html
    assert '<td class="status-environment-error">environment error</td>' in html
    assert "1 environment error, 1 finished" in html or "1 finished, 1 environment error" in html


def test_members_band_median_and_quartiles_by_hand():
    grid = np.array([0.0, 10, 20, 30, 40])
    held = plots._hold(np.array([10.0, 30]), np.array([1.0, 3.0]), grid, end=35.0)
    np.testing.assert_array_equal(held, [np.nan, 1, 1, 3, np.nan])
    stacked = np.array([[1.0, 2, np.nan], [3, 4, np.nan], [5, 9, 7], [7, 10, np.nan]])
    count, q25, med, q75 = plots._median_band(stacked)
    assert count.tolist() == [4, 4, 1]
    np.testing.assert_allclose(med, [4, 6.5, 7])
    np.testing.assert_allclose(q25, [2.5, 3.5, 7])
    np.testing.assert_allclose(q75, [5.5, 9.25, 7])


# ---------------------------------------------------------------- eval and record


def test_eval_of_a_population_evaluates_each_member_as_its_own_folder(pop):
    result = runner.invoke(app, ["eval", str(pop), "--episodes", "2", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert [m["member"] for m in data["members"]] == list(MEMBERS)
    alone = [evaluate_run(pop / m["member"], episodes=2) for m in data["members"]]
    assert [m["returns"] for m in data["members"]] == [a.returns for a in alone]
    assert [m["run_seed"] for m in data["members"]] == [0, 1, 2, 3]
    expect = summarize([a.mean for a in alone])
    assert data["pooled"]["mean_return"] == expect and data["pooled"]["evaluated"] == 4
    text = runner.invoke(app, ["eval", str(pop), "--episodes", "2"])
    assert text.exit_code == 0, text.output
    for m, a in zip(data["members"], alone, strict=True):
        assert f"{m['member']}: 2 episodes  mean {a.mean:.2f}" in text.stdout
    assert f"pooled over 4 of 4 members: mean return {expect['mean']:.2f}, IQM {expect['iqm']:.2f}" in text.stdout


def test_eval_of_a_population_tells_a_member_without_checkpoint(pop, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(pop, copy)
    shutil.rmtree(copy / "seed_1" / "checkpoints")
    data = json.loads(runner.invoke(app, ["eval", str(copy), "--episodes", "2", "--json"]).stdout)
    assert "error" in data["members"][1] and "mean_return" in data["members"][0]
    assert data["pooled"]["evaluated"] == 3 and data["pooled"]["members"] == 4
    bad = runner.invoke(app, ["eval", str(copy), "--checkpoint", "soon"])
    assert bad.exit_code == 2 and "--checkpoint = 'soon'" in bad.output


def test_record_and_the_api_on_a_population_name_a_member(pop):
    result = runner.invoke(app, ["record", str(pop)])
    assert result.exit_code == 2
    assert "population of 4 members" in result.output and f"dqnlab record {pop / 'seed_0'}" in result.output
    for call in (lambda: dqnlab.load(pop), lambda: dqnlab.evaluate(pop, episodes=1)):
        with pytest.raises(CheckpointError, match=r"population of 4 members .*seed_0"):
            call()


# ---------------------------------------------------------------- the Python API


def test_api_train_population_and_resume_dispatch(looped, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = dqnlab.load_config("cartpole", SMALL)
    paused = dqnlab.train_population(cfg, "0-1", progress=False, pause_at=700)  # default folder: runs/cartpole
    assert paused.run_dir == Path("runs/cartpole") and (tmp_path / "runs/cartpole/population.json").is_file()
    assert {m["status"] for m in paused.members} == {"interrupted"}
    with pytest.raises(ConfigError, match="overrides"):
        dqnlab.resume("runs/cartpole", ["train.total_steps=3000"])
    done = dqnlab.resume("runs/cartpole", progress=False)
    assert isinstance(done, prun.PopulationResult)
    assert [m["status"] for m in done.members] == ["finished", "finished"]
    assert done.pooled["members"] == 2 and done.pooled["final_eval_mean"]["n"] == 2
    assert [s["resumes"] for s in summaries(tmp_path / "runs" / "cartpole", ("seed_0", "seed_1"))] == [1, 1]


def test_api_train_population_from_configs(looped, tmp_path):
    cfg = dqnlab.load_config("cartpole", SMALL)
    other = cfg.model_copy(update={"seed": 3, "agent": cfg.agent.model_copy(update={"lr": 0.01})})
    result = dqnlab.train_population(configs=[cfg, other], out_dir=tmp_path / "p", progress=False)
    manifest = json.loads((tmp_path / "p" / "population.json").read_text())
    assert [(m["dir"], m["seed"]) for m in manifest["members"]] == [("seed_0", 0), ("seed_3", 3)]
    assert [m["status"] for m in result.members] == ["finished", "finished"]
    assert dqnlab.load_config(str(tmp_path / "p" / "seed_3" / "config.yaml")).agent.lr == 0.01


def test_api_train_population_refuses_what_it_cannot_train(tmp_path):
    cfg = dqnlab.load_config("cartpole", SMALL)
    cases = [
        (dict(config=cfg), "seeds = None"),
        (dict(config=cfg, seeds=[0, 0]), "seed 0 is named twice"),
        (dict(config=cfg, seeds=[0, -1]), r"seeds = \[0, -1\].*non-negative"),
        (dict(config=cfg, seeds="3-1"), "backwards"),
        (dict(config=cfg, configs=[cfg]), "one of the two"),
        (dict(), "one of the two"),
        (dict(configs=[cfg], seeds=[0]), "each config carries its own seed"),
        (dict(configs=[]), "non-empty list"),
        (dict(configs=[cfg, cfg.model_copy(update={"net": cfg.net.model_copy(update={"hidden": [8]})})]),
         "net = "),
    ]
    for kwargs, says in cases:
        with pytest.raises(ConfigError, match=says):
            dqnlab.train_population(out_dir=tmp_path / "x", progress=False, **kwargs)
    assert not (tmp_path / "x" / "population.json").exists()
