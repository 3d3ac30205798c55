"""The studies' claims against results: the claims file, the metrics of a run folder (checked against numbers
worked by hand on run folders written in the loop's own formats), the verdicts, "not run", the README's table
between its markers, and ``dqnlab studies`` on a tiny run."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError
from dqnlab.experiments import load_grid
from dqnlab.report.stats import summarize
from dqnlab.studies import load_claims
from dqnlab.studies import metrics as m
from dqnlab.studies import table as st
from dqnlab.studies.run import grid_data, sources
from dqnlab.studies.schema import Claim, Study, shipped_claims_path

# metrics.csv's columns as the loop writes them (from tiny real runs of study1-qwop and study3-crowdnav)
BASE = ["episode", "step", "return", "length", "epsilon", "loss", "wall_s", "score", "train_return", "variability",
        "top_action"]
QWOP = [*BASE, "distance", "time", "game_time", "fell", "finished", "combination_variability", "top_combination"]
CROWDNAV = [*BASE, "time", "success", "collision", "timeout"]


def summary(**over):
    """summary.json as the loop writes it (a tiny real study2-cartpole run), with ``over`` replacing fields."""
    s = {"status": "finished", "name": "t", "env_id": "CartPole-v1", "seed": 0, "env_steps": 400, "episodes": 16,
         "gradient_steps": 301, "wall_s": 0.45, "train_wall_s": 0.43, "steps_per_s": 938.1, "final_eval_mean": 9.0,
         "final_eval_score": 9.0, "final_eval_min": 8.0, "final_eval_step": 400, "best_eval_mean": 9.0,
         "best_eval_score": 9.0, "best_eval_step": 400, "solved_at_step": None, "solved_at_train_s": None,
         "stop_metric": "return", "stop_reason": "reached train.total_steps = 400", "resumes": 0,
         "dqnlab_version": "0.1.0"}
    s.update(over)
    return s


def write_run(run_dir: Path, summ: dict | None = None, episodes: list[dict] | None = None,
              columns: list[str] = BASE, values: list[tuple] | None = None, done: bool = True) -> Path:
    """A run folder: summary.json, metrics.csv (a row per episode; missing fields written as the loop's defaults),
    values.csv, and done.json as a grid trial leaves it."""
    run_dir.mkdir(parents=True, exist_ok=True)
    summ = summ or summary()
    (run_dir / "summary.json").write_text(json.dumps(summ, indent=2))
    with (run_dir / "metrics.csv").open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns)
        for i, ep in enumerate(episodes or [], 1):
            row = {"episode": i, "step": 10 * i, "return": 10, "length": 10, "epsilon": 1, "loss": "",
                   "wall_s": 0.01 * i, "score": ep.get("return", 10), "train_return": ep.get("return", 10),
                   "variability": 0.5, "top_action": 0, **ep}
            w.writerow([row.get(c, "") for c in columns])
    if values is not None:
        with (run_dir / "values.csv").open("w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["episode", "t", "q_taken", "return"])
            w.writerows(values)
    if done:
        (run_dir / "done.json").write_text(json.dumps({"id": run_dir.name, "status": "finished", "summary": summ}))
    return run_dir


def write_grid(folder: Path, trials: list[tuple[dict[str, str], dict]]) -> Path:
    """A grid folder's grid.json with ``trials`` (labels, write_run keywords), each written as a run folder."""
    recs = []
    for labels, kw in trials:
        tid = "/".join(labels.values())
        recs.append({"id": tid, "labels": labels, "run_dir": f"trials/{tid}", "status": "finished", "error": None,
                     "attempts": 1, "config_sha": "x"})
        if kw is not None:
            write_run(folder / "trials" / tid, **kw)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "grid.json").write_text(json.dumps({"name": folder.name, "axes": list(trials[0][0]),
                                                  "trials": recs}))
    return folder


def claim(**over) -> Claim:
    data = {"id": "c", "quote": "CartPole B: 500", "grid": "study2",
            "cell": {"game": "CartPole-v1", "net.name": "study2-b"}, "metric": "final_score", "target": 500,
            "rule": "within", "tolerance": 25}
    data.update(over)
    return Claim.model_validate(data)


# ---- the shipped claims file


def test_shipped_claims_cover_the_four_studies_and_002s_table_1():
    data = load_claims()
    assert [s.study for s in data.studies] == ["000", "001", "002", "003"]
    for s in data.studies:
        assert s.claims and all(c.quote for c in s.claims)
    # the final-score claims say what each study-2 grid's own reference says, cell by cell
    for grid in ("study2", "study2code"):
        ref = yaml.safe_load((shipped_claims_path().parent.parent / "grids" / f"{grid}.yaml").read_text())
        ref = ref["table"]["reference"]
        cells = {(c.cell["game"], c.cell["net.name"]): c.target for c in data.studies[2].claims
                 if c.grid == grid and c.metric == "final_score"}
        assert cells == {(g, n): v for g, row in ref.items() for n, v in row.items()}, grid
    assert sources(data.studies) == [("grid", "study0"), ("grid", "study1"), ("grid", "study2"),
                                     ("grid", "study2code"), ("preset", "study3-crowdnav")]
    # 001's claims are measured twice, with held keys and with tapped, and the two cells are the study1 grid's
    cells = [c.cell for c in data.studies[1].claims]
    assert cells == [{"keys": "held"}] * 4 + [{"keys": "tapped"}] * 4
    assert {t.labels["keys"] for t in load_grid("study1").trials} == {"held", "tapped"}


# ---- metrics, against numbers by hand


def test_summary_metrics_and_the_stop(tmp_path):
    run = write_run(tmp_path / "a", summary(final_eval_score=13.5, final_eval_mean=-120.0, episodes=97,
                                            stop_reason="return >= 500 for 20 episodes in a row"))
    assert m.measure("final_score", run) == m.Measured(13.5)
    assert m.measure("final_return", run) == m.Measured(-120.0)
    assert m.measure("stop_episode", run) == m.Measured(97.0, censored=False)
    assert m.measure("stopped", run).value == 1.0
    budget = write_run(tmp_path / "b", summary(episodes=1000, stop_reason="reached train.max_episodes = 1000"))
    assert m.measure("stop_episode", budget) == m.Measured(1000.0, censored=True)
    assert m.measure("stopped", budget).value == 0.0
    no_eval = write_run(tmp_path / "c", summary(final_eval_score=None))
    with pytest.raises(m.NoValue, match="final_eval_score"):
        m.measure("final_score", no_eval)
    with pytest.raises(m.NoValue, match="no summary.json"):
        m.measure("final_score", tmp_path / "missing")


def test_qwop_window_metrics(tmp_path):
    # episodes 1..6; the window [3, 5]: variability 0.6, 0.8, 1.0 -> 0.8; tops J, J, K -> J 2/3; lengths 500, 500, 80
    eps = [{"combination_variability": v, "variability": v / 2, "top_combination": t, "length": n}
           for v, t, n in [(0.1, 0, 30), (0.2, 9, 40), (0.6, 9, 500), (0.8, 9, 500), (1.0, 10, 80), (0.4, 9, 500)]]
    run = write_run(tmp_path / "q", episodes=eps, columns=QWOP)
    assert m.measure("dominant_action_share", run, {"first": 3, "last": 5}).value == pytest.approx(0.8)
    assert m.measure("dominant_action_share", run, {"first": 3, "last": 5, "over": "actions"}).value == \
        pytest.approx(0.4)
    assert m.measure("top_action_share", run, {"action": "J", "first": 3, "last": 5}).value == pytest.approx(2 / 3)
    assert m.measure("top_action_share", run, {"action": "K", "first": 3}).value == pytest.approx(1 / 4)
    assert m.measure("cap_share", run, {"cap": 500, "first": 3, "last": 5}).value == pytest.approx(2 / 3)
    assert m.measure("cap_share", run, {"cap": 500}).value == pytest.approx(3 / 6)
    with pytest.raises(m.NoValue, match="ended after 6 episodes, before episode 301"):
        m.measure("cap_share", run, {"first": 301})
    with pytest.raises(ValueError, match="letters"):
        m.measure("top_action_share", run, {"action": "Z"})
    # a run of another environment has no such column
    with pytest.raises(m.NoValue, match="no column 'combination_variability'"):
        m.measure("dominant_action_share", write_run(tmp_path / "cp", episodes=[{}]))


def test_crowdnav_metrics(tmp_path):
    # returns 1..10 for episodes 1..10; goals in episodes 2, 3 and 9; timeouts in 8, 9, 10
    eps = [{"return": r, "success": r in (2, 3, 9), "collision": r not in (2, 3, 9, 8, 10),
            "timeout": r in (8, 9, 10)} for r in range(1, 11)]
    run = write_run(tmp_path / "c", episodes=eps, columns=CROWDNAV)
    assert (run / "metrics.csv").read_text().splitlines()[2].endswith("True,False,False")  # booleans as the loop
    assert m.measure("goal_episodes", run, {"first": 1, "last": 5}).value == 2.0
    assert m.measure("goal_episodes", run, {"last": None}).value == 3.0
    # late [6, 10] mean 8 minus early [1, 5] mean 3
    assert m.measure("return_rise", run, {"early": [1, 5], "late": [6, 10]}).value == pytest.approx(5.0)
    assert m.measure("window_mean_return", run, {"first": 8}).value == pytest.approx(9.0)
    assert m.measure("window_mean", run, {"column": "timeout", "first": 7}).value == pytest.approx(3 / 4)


def _study0_run(tmp_path: Path, name: str, lengths: list[int], errors: dict[int, float]) -> Path:
    """A study 000 run: episodes of these lengths; in values.csv each episode's steps return 2 and are predicted
    2 * (1 + error) (error 0.1 unless given), so the episode's relative error is exactly its ``error``."""
    values = []
    for ep, n in enumerate(lengths, 1):
        e = errors.get(ep, 0.1)
        values += [(ep, t, 2.0 * (1 + e), 2.0) for t in range(min(n, 3))]
    return write_run(tmp_path / name, episodes=[{"length": n} for n in lengths], values=values)


def test_value_pattern_by_hand(tmp_path):
    params = {"early": 5, "last": 5, "confusion_window": 3}
    base = [10, 12, 10, 11, 10, 12, 60, 20, 15, 30, 50, 55, 60, 58, 60]  # median of the first 5: 10; spike at 7 (60)
    assert m.measure("value_pattern", _study0_run(tmp_path, "yes", base, {8: 0.5}), params).value == 1.0
    # predictions not good at first
    bad = {i: 0.9 for i in range(1, 6)} | {8: 2.0}
    assert m.measure("value_pattern", _study0_run(tmp_path, "early", base, bad), params).value == 0.0
    # no spike: no episode reaches 3 x 10
    flat = [10, 12, 10, 11, 10, 12, 25, 20, 15, 29, 28, 25, 29, 28, 29]
    assert m.measure("value_pattern", _study0_run(tmp_path, "flat", flat, {8: 0.5}), params).value == 0.0
    # no confusion: the error after the spike stays under 2 x 0.1 (the 0.5 comes 4 episodes after it)
    assert m.measure("value_pattern", _study0_run(tmp_path, "calm", base, {11: 0.5}), params).value == 0.0
    # no learning: the last 5 episodes' median length 40 < 0.75 x 60
    late = base[:10] + [40, 40, 40, 40, 40]
    assert m.measure("value_pattern", _study0_run(tmp_path, "late", late, {8: 0.5}), params).value == 0.0
    with pytest.raises(m.NoValue, match="needs more than 10"):
        m.measure("value_pattern", _study0_run(tmp_path, "short", base[:8], {}), params)


# ---- verdicts


@pytest.mark.parametrize(("rule", "tol", "value", "low", "high", "ok"), [
    ("within", 25, 476, 0, 0, True), ("within", 25, 474.9, 0, 1000, False),
    ("interval", 0, 0, 90, 110, True), ("interval", 0, 0, 101, 110, False), ("interval", 5, 0, 104, 110, True),
    ("at_least", 0, 100, 0, 0, True), ("at_least", 0, 99.9, 0, 0, False), ("at_least", 1, 99, 0, 0, True),
    ("at_most", 0, 100, 0, 0, True), ("at_most", 0, 100.1, 0, 0, False), ("at_most", 0.5, 100.5, 0, 0, True),
])
def test_decide(rule, tol, value, low, high, ok):
    c = claim(rule=rule, tolerance=tol, target=100 if rule != "within" else 500)
    assert st.decide(c, value, low, high) is ok


def test_claim_result_pools_the_cell_with_report_stats(tmp_path):
    scores = [480.0, 500.0, 490.0, 100.0, 500.0]
    trials = [({"game": "CartPole-v1", "net.name": "study2-b", "seed": f"s{i}"},
               {"summ": summary(final_eval_score=v)}) for i, v in enumerate(scores)]
    trials += [({"game": "CartPole-v1", "net.name": "study2-a", "seed": "s0"}, {"summ": summary(final_eval_score=1)})]
    write_grid(tmp_path / "study2", trials)
    c = claim(why="a measured reason")
    r = st.claim_result(Study(study="002", claims=[c]), c, tmp_path)
    s = summarize(scores)
    assert (r.value, r.ci_low, r.ci_high, r.n, r.trials) == (s["iqm"], s["ci_low"], s["ci_high"], 5, 5)
    assert r.value == pytest.approx((480 + 490 + 500) / 3)  # the middle three of five
    assert r.verdict == st.REPRODUCED and r.why is None and not r.few
    assert st.result_text(r).startswith("IQM 490 [")
    strict = claim(why="a measured reason", tolerance=5)
    r = st.claim_result(Study(study="002", claims=[strict]), strict, tmp_path)
    assert r.verdict == st.NOT_REPRODUCED and r.why == "a measured reason"
    med = claim(statistic="median", rule="interval", target=100, tolerance=0)
    r = st.claim_result(Study(study="002", claims=[med]), med, tmp_path)
    assert r.value == float(np.median(scores)) and r.ci_low <= r.value <= r.ci_high


def test_not_run_unfinished_and_no_value(tmp_path):
    c = claim()
    study = Study(study="002", claims=[c])
    assert st.claim_result(study, c, tmp_path).verdict == st.NOT_RUN  # no grid folder at all
    labels = [{"game": "CartPole-v1", "net.name": "study2-b", "seed": f"s{i}"} for i in range(3)]
    write_grid(tmp_path / "study2", [(lab, {"done": False}) for lab in labels])
    r = st.claim_result(study, c, tmp_path)
    assert r.verdict == st.NOT_RUN and st.result_text(r) == "0 of 3 trials finished"
    # one finished, one finished without an evaluation, one still not finished
    write_run(tmp_path / "study2" / "trials" / "CartPole-v1/study2-b/s0", summary(final_eval_score=500.0))
    write_run(tmp_path / "study2" / "trials" / "CartPole-v1/study2-b/s1", summary(final_eval_score=None))
    r = st.claim_result(study, c, tmp_path)
    assert r.verdict == st.REPRODUCED and r.n == 1 and r.few
    text = st.result_text(r)
    assert "over 1 seed;" in text and "1 gave no value" in text and "1 of 3 trials not finished" in text
    table = st.markdown_table([r])
    assert "| 002 | \"CartPole B: 500\"" in table and st.FEW in table and "1 reproduced, 0 not reproduced" in table


def test_write_and_readme_between_markers(tmp_path):
    c = claim()
    rows = st.results([Study(study="002", claims=[c])], tmp_path)
    path = st.write(rows, tmp_path / "out", "dqnlab studies --run")
    assert "dqnlab studies --run" in path.read_text() and "not run" in path.read_text()
    assert json.loads((tmp_path / "out" / "studies.json").read_text())["claims"][0]["verdict"] == "not run"
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{st.BEGIN}\nold table\n{st.END}\nafter\n")
    st.rewrite_readme(readme, "new table\n")
    assert readme.read_text() == f"# x\n\nbefore\n{st.BEGIN}\nnew table\n{st.END}\nafter\n"
    st.rewrite_readme(readme, "newer\n")  # again: only the block changes
    assert readme.read_text() == f"# x\n\nbefore\n{st.BEGIN}\nnewer\n{st.END}\nafter\n"
    for text, what in [("no markers\n", "appears 0 times"), (f"{st.BEGIN}\n{st.BEGIN}\n{st.END}\n", "appears 2 times"),
                       (f"{st.END}\n{st.BEGIN}\n", "comes before")]:
        readme.write_text(text)
        with pytest.raises(ValueError, match=what):
            st.rewrite_readme(readme, "t")
        assert readme.read_text() == text  # untouched


# ---- bad claims files


def _claims_file(tmp_path: Path, **over) -> Path:
    c = {"id": "c", "quote": "q", "grid": "study2", "cell": {"game": "CartPole-v1"}, "metric": "final_score",
         "target": 500, "rule": "within", "tolerance": 25}
    c.update(over)
    c = {k: v for k, v in c.items() if v is not None}
    path = tmp_path / "claims.yaml"
    path.write_text(yaml.safe_dump({"studies": [{"study": "002", "claims": [c]}]}))
    return path


@pytest.mark.parametrize(("over", "message"), [
    ({"metric": "best_ever"}, r"claims\[c\]\.metric = 'best_ever': unknown; the metrics are final_score"),
    ({"params": {"windw": 3}}, r"params\.windw: not a parameter of final_score; it takes none"),
    ({"metric": "cap_share", "params": {"capp": 3}}, r"params\.capp: not a parameter of cap_share; it takes cap"),
    ({"preset": "study2-cartpole"}, "give exactly one of grid .* or preset"),
    ({"grid": None}, "give exactly one of grid"),
    ({"grid": "study9"}, r"\.grid = 'study9': no such grid; the shipped grids are"),
    ({"grid": None, "cell": None, "preset": "nope"}, r"\.preset = 'nope': no such preset"),
    ({"cell": {"gaem": "CartPole-v1"}}, r"cell\.gaem: not an axis of grid study2; its axes are game, net\.name"),
    ({"cell": {"game": "Pong"}}, r"cell\.game = 'Pong': grid study2 has no such label; its labels are Acrobot-v1"),
    ({"rule": "roughly"}, r"studies\[002\]\.claims\[c\]\.rule: Input should be 'within'.*\(got 'roughly'\)"),
    ({"tolerance": -1}, r"claims\[c\]\.tolerance: Input should be greater than or equal to 0 \(got -1\)"),
    ({"statistic": "max"}, r"statistic: Input should be 'iqm', 'mean' or 'median' \(got 'max'\)"),
    ({"target": None}, r"claims\[c\]\.target: Field required"),
    ({"extra": 1}, r"claims\[c\]\.extra: Extra inputs are not permitted"),
])
def test_bad_claims_files_name_the_field(tmp_path, over, message):
    with pytest.raises(ConfigError, match=message):
        load_claims(_claims_file(tmp_path, **over))


def test_bad_claims_files_whole(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("studies: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_claims(path)
    path.write_text("- 1\n")
    with pytest.raises(ConfigError, match="expected a mapping with `studies"):
        load_claims(path)
    one = {"id": "c", "quote": "q", "preset": "study2-cartpole", "metric": "final_score", "target": 1,
           "rule": "at_least"}
    path.write_text(yaml.safe_dump({"studies": [{"study": "002", "claims": [one, one]}]}))
    with pytest.raises(ConfigError, match="two claims share the id 'c'"):
        load_claims(path)
    path.write_text(yaml.safe_dump({"studies": [{"study": "002", "claims": [one]}] * 2}))
    with pytest.raises(ConfigError, match="study 002 is listed twice"):
        load_claims(path)
    with pytest.raises(ConfigError, match="cannot read it"):
        load_claims(tmp_path / "absent.yaml")
    with pytest.raises(ConfigError, match="--only: no study '009'"):
        load_claims(_claims_file(tmp_path)).select(["009"])


def test_grid_data_seeds_and_overrides():
    g = grid_data("grid", "study2", 5, ["train.total_steps=300"])
    assert g["axes"]["seed"] == [0, 1, 2, 3, 4] and g["set"] == {"train.total_steps": 300}
    assert "5 seeds each." in g["description"] and "10 seeds" not in g["description"]
    assert list(g["axes"]["game"]) == ["CartPole-v1", "MountainCar-v0", "Acrobot-v1", "Acrobot-v1-strict"]
    assert grid_data("grid", "study0", None, [])["axes"]["seed"] == [0, 1, 2]
    p = grid_data("preset", "study1-qwop", None, [])
    assert (p["base"], p["axes"], "set" in p) == ("study1-qwop", {"seed": [0, 1, 2]}, False)


# ---- the command


def test_cli_tabulates_an_empty_folder_and_refuses_a_readme_without_markers(tmp_path):
    result = CliRunner().invoke(app, ["studies", "--out", str(tmp_path / "s"), "--only", "2,003"])
    assert result.exit_code == 0, result.output
    assert "| 002 |" in result.stdout and "| 003 |" in result.stdout and "| 000 |" not in result.stdout
    md = (tmp_path / "s" / "STUDIES.md").read_text()  # every study, whatever --only printed
    n = sum(len(s.claims) for s in load_claims().studies)
    assert "| 000 |" in md and "| 001 |" in md and f"0 reproduced, 0 not reproduced, {n} not run" in md
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    result = CliRunner().invoke(app, ["studies", "--out", str(tmp_path / "s"), "--readme", str(readme)])
    assert result.exit_code == 2 and "<!-- studies:begin --> appears 0 times" in result.output
    result = CliRunner().invoke(app, ["studies", "--out", str(tmp_path / "s"), "--set", "train.total_steps=3"])
    assert result.exit_code == 2 and "--set changes the runs: give it with --run" in result.output


def test_cli_runs_one_cheap_claim_and_rewrites_the_readme(tmp_path):
    claims = tmp_path / "claims.yaml"
    claims.write_text(yaml.safe_dump({"studies": [{"study": "002", "claims": [
        {"id": "cp", "quote": "CartPole B: 500", "preset": "study2-cartpole", "metric": "final_score",
         "target": 500, "rule": "within", "tolerance": 25, "why": "a short budget"},
        {"id": "cp-stop", "quote": "B ~100", "preset": "study2-cartpole", "metric": "stop_episode",
         "statistic": "median", "target": 100, "rule": "interval", "tolerance": 25}]}]}))
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{st.BEGIN}\n{st.END}\nrest\n")
    out = tmp_path / "studies"
    args = ["studies", "--run", "--claims", str(claims), "--out", str(out), "--seeds", "1", "--workers", "1",
            "--set", "train.total_steps=300", "--set", "train.learning_starts=100", "-q", "--readme", str(readme)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    done = out / "study2-cartpole" / "trials" / "s0" / "done.json"
    summ = json.loads(done.read_text())["summary"]
    assert summ["env_steps"] == 300
    text = readme.read_text()
    assert text.startswith(f"intro\n{st.BEGIN}\n| study |") and text.endswith(f"{st.END}\nrest\n")
    score = f"{summ['final_eval_score']:.4g}"
    assert f"IQM {score} [{score}, {score}]{st.FEW} over 1 seed | not reproduced | a short budget |" in text
    assert f"median {summ['episodes']} [" in text and "1 never stopped" in text
    assert "Written by `dqnlab studies --run --seeds 1" in text
    # again: the finished trial is kept, not rerun
    before = done.stat().st_mtime_ns
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert done.stat().st_mtime_ns == before
    assert json.loads((out / "study2-cartpole" / "grid.json").read_text())["runs"][-1]["trials_run"] == 0
