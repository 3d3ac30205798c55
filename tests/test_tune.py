"""dqnlab tune: the space file and its errors, the study in its database (resume, a killed trial rerun),
pruning, conditional parameters, best.yaml, trial folders, the CLI and the report's figures. CartPole at a
few thousand env steps a trial."""

from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
from importlib import resources
from pathlib import Path

import optuna
import pytest
import yaml
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError, load_config
from dqnlab.tune.search import prepare, search
from dqnlab.tune.space import parse_space
from dqnlab.tune.trial import sample

FAST = ["train.eval_episodes=3"]
TINY = {
    "params": {"agent.lr": {"type": "float", "low": 1.0e-3, "high": 4.0e-3, "log": True}},
    "objective": {"metric": "best"},
    "budget": {"total_steps": 2000, "seeds": 1, "eval_every": 1000},
    "sampler": {"name": "random", "seed": 0},
    "pruner": "none",
}


def write_space(tmp_path: Path, data: dict, name: str = "space.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def frozen(out: Path) -> list[optuna.trial.FrozenTrial]:
    return optuna.load_study(study_name=out.resolve().name, storage=f"sqlite:///{out / 'tune.db'}").get_trials()


def test_a_study_writes_trial_run_folders_and_a_best_preset(tmp_path):
    out = tmp_path / "search"
    s = prepare("cartpole", write_space(tmp_path, TINY), out, overrides=FAST)
    result = search(s, 2)
    trials = frozen(out)
    assert [t.state.name for t in trials] == ["COMPLETE", "COMPLETE"]
    for t in trials:  # an ordinary run folder, trained with the trial's params and the search's budget
        folder = out / "trials" / f"{t.number:04d}"
        assert t.user_attrs["folder"] == f"trials/{t.number:04d}"
        cfg = load_config(str(folder / "config.yaml"))
        assert cfg.agent.lr == t.params["agent.lr"] and cfg.train.total_steps == 2000
        summary = json.loads((folder / "summary.json").read_text())
        assert t.value == pytest.approx(summary["best_eval_mean"])
    best = max(trials, key=lambda t: t.value)
    preset = load_config(str(out / "best.yaml"))
    assert preset.agent.lr == best.params["agent.lr"]
    assert preset.train.total_steps == load_config("cartpole").train.total_steps  # the base's budget, not 2000
    assert preset.train.eval_episodes == 3  # the base's --set carried over
    assert yaml.safe_load((out / "best.yaml").read_text())["extends"] == "cartpole"
    rows = (out / "trials.csv").read_text().splitlines()
    assert rows[0].startswith("number,state,value") and "agent.lr" in rows[0] and len(rows) == 3
    assert result.outputs["best"]["number"] == best.number


def test_the_same_command_continues_the_study_and_keeps_its_trials(tmp_path):
    out, space = tmp_path / "search", write_space(tmp_path, TINY)
    search(prepare("cartpole", space, out, overrides=FAST), 2)
    before = {t.number: (t.params, t.value, t.datetime_complete) for t in frozen(out)}
    summaries = {n: (out / "trials" / f"{n:04d}" / "summary.json").read_text() for n in before}
    s = prepare("cartpole", space, out, overrides=FAST)
    assert s.resumed
    search(s, 4)
    trials = frozen(out)
    assert len(trials) == 4 and all(t.state.name == "COMPLETE" for t in trials)
    assert {t.number: (t.params, t.value, t.datetime_complete) for t in trials[:2]} == before
    assert {n: (out / "trials" / f"{n:04d}" / "summary.json").read_text() for n in before} == summaries
    assert trials[2].params != trials[0].params  # a new sampler seed for the continued study


@pytest.mark.filterwarnings("ignore:Heartbeat of storage")  # the test asks for trials by hand, not optimize()
def test_a_trial_left_running_by_a_killed_process_reruns_with_its_params(tmp_path):
    out, space = tmp_path / "search", write_space(tmp_path, TINY)
    s = prepare("cartpole", space, out, overrides=FAST)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    t = s.study.ask()
    lr = t.suggest_float("agent.lr", 1.0e-3, 4.0e-3, log=True)
    t.set_user_attr("host", socket.gethostname())
    t.set_user_attr("pid", dead.pid)
    alive = s.study.ask()  # a trial another live process runs: left alone
    alive.suggest_float("agent.lr", 1.0e-3, 4.0e-3, log=True)
    alive.set_user_attr("host", socket.gethostname())
    alive.set_user_attr("pid", os.getpid())
    s = prepare("cartpole", space, out, overrides=FAST)
    assert s.recovered == [0]
    s.study.tell(alive, state=optuna.trial.TrialState.FAIL)  # let it go, so the search can end
    search(s, 2)
    trials = frozen(out)
    assert trials[0].state.name == "FAIL"
    rerun = [x for x in trials if x.user_attrs.get("retry_of") == 0]
    assert len(rerun) == 1 and rerun[0].state.name == "COMPLETE" and rerun[0].params["agent.lr"] == lr
    assert (out / rerun[0].user_attrs["folder"] / "summary.json").is_file()


@pytest.mark.parametrize("objective", [{"metric": "best"},
                                       # neither trial reaches 475 in 4000 steps: only the shortfall tells them
                                       {"metric": "steps_to", "threshold": 475}])
def test_pruning_stops_a_hopeless_trial_and_counts_the_steps_not_spent(tmp_path, objective):
    space = {**TINY, "params": {"agent.lr": {"type": "categorical", "choices": [0.0023, 1.0e-9]}},
             "objective": objective,
             "budget": {"total_steps": 4000, "seeds": 1, "eval_every": 1000},
             "pruner": {"name": "median", "startup_trials": 1, "warmup_steps": 2000}}
    out = tmp_path / "search"
    s = prepare("cartpole", write_space(tmp_path, space), out, overrides=FAST)
    s.study.enqueue_trial({"agent.lr": 0.0023})
    s.study.enqueue_trial({"agent.lr": 1.0e-9})  # learns nothing: pruned at its first evaluation past warm-up
    result = search(s, 2)
    good, bad = frozen(out)
    assert good.state.name == "COMPLETE" and bad.state.name == "PRUNED"
    assert bad.user_attrs["env_steps"] < 4000
    assert bad.user_attrs["steps_not_spent"] == 4000 - bad.user_attrs["env_steps"]
    assert result.outputs["steps_not_spent"] == bad.user_attrs["steps_not_spent"]
    summary = json.loads((out / "trials" / "0001" / "summary.json").read_text())
    assert "pruned by the search" in summary["stop_reason"] and summary["status"] == "finished"


def test_a_conditional_parameter_is_sampled_only_when_its_condition_holds():
    space = parse_space({
        "params": {"agent.target": {"type": "categorical", "choices": ["td", "nstep"]},
                   "agent.n_step": {"type": "int", "low": 2, "high": 5, "when": {"agent.target": "nstep"}},
                   "net.hidden": {"type": "categorical", "choices": [[32], [64, 64]]}},
        "budget": {"total_steps": 1000}})
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    seen = []
    study.optimize(lambda t: (seen.append(sample(t, space)), 0.0)[1], n_trials=30)
    assert {v["agent.target"] for v in seen} == {"td", "nstep"}
    for v in seen:
        assert ("agent.n_step" in v) == (v["agent.target"] == "nstep")
        assert v["net.hidden"] in ([32], [64, 64])  # a list choice, as the config takes it
    for t in study.trials:
        assert ("agent.n_step" in t.params) == (t.params["agent.target"] == "nstep")


def test_several_seeds_train_as_one_population_whose_iqm_is_the_value(tmp_path):
    space = {**TINY, "budget": {"total_steps": 1500, "seeds": 2, "eval_every": 500}}
    out = tmp_path / "search"
    search(prepare("cartpole", write_space(tmp_path, space), out, overrides=FAST), 1)
    (t,) = frozen(out)
    folder = out / "trials" / "0000"
    assert (folder / "population.json").is_file() and t.user_attrs["kind"] == "population"
    bests = [json.loads((folder / f"seed_{s}" / "summary.json").read_text())["best_eval_mean"] for s in (0, 1)]
    assert t.value == pytest.approx(sum(bests) / 2)  # the IQM of two values is their mean
    assert t.user_attrs["env_steps"] >= 2 * 1500


def _rows(path: Path) -> list[dict[str, str]]:
    """A CSV's rows without its wall-clock columns."""
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if "wall" not in k} for r in csv.DictReader(f)]


def test_the_on_eval_seam_changes_nothing_until_it_stops_a_run(tmp_path):
    from dqnlab.training.run import run

    cfg = load_config("cartpole", ["train.total_steps=2000", "train.eval_every=500", *FAST])
    run(cfg, tmp_path / "plain", progress=False)
    calls = []
    run(cfg, tmp_path / "seen", progress=False, on_eval=lambda step, means: calls.append((step, means)))
    for name in ("evals.csv", "metrics.csv"):
        assert _rows(tmp_path / "plain" / name) == _rows(tmp_path / "seen" / name)
    evals = _rows(tmp_path / "plain" / "evals.csv")
    assert [m for _, (m,) in calls] == pytest.approx([float(r["mean"]) for r in evals][: len(calls)], rel=1e-5)
    assert len(calls) >= 3
    stopped = run(cfg, tmp_path / "stopped", progress=False, on_eval=lambda step, means: "enough")
    assert stopped.summary["stop_reason"] == "enough" and stopped.summary["env_steps"] < 1000
    assert stopped.summary["status"] == "finished"


@pytest.mark.parametrize("change, words", [
    ({"params": {}}, ["params is empty"]),
    ({"params": {"agent.lrr": {"type": "float", "low": 0.1, "high": 0.2}}}, ["agent.lrr", "'lrr'", "lr"]),
    ({"params": {"agnt.lr": {"type": "float", "low": 0.1, "high": 0.2}}}, ["agnt", "agent"]),
    ({"params": {"agent": {"type": "float", "low": 0.1, "high": 0.2}}}, ["agent is a section"]),
    ({"params": {"replay.batch_size": {"type": "float", "low": 16, "high": 64}}},
     ["replay.batch_size", "type float", "use type int"]),
    ({"params": {"agent.double": {"type": "int", "low": 0, "high": 1}}}, ["agent.double", "type int", "bool"]),
    ({"params": {"agent.gamma": {"type": "float", "low": 0.9, "high": 1.5}}}, ["agent.gamma", "high 1.5", "1"]),
    ({"params": {"agent.lr": {"type": "float", "low": 0.1, "high": 0.01}}}, ["low (0.1) must be <= high (0.01)"]),
    ({"params": {"agent.lr": {"type": "float", "low": 0, "high": 0.01, "log": True}}}, ["log = true needs low > 0"]),
    ({"params": {"agent.target": {"type": "categorical", "choices": ["td", "sarsa"]}}},
     ["agent.target", "'sarsa'", "nstep"]),
    ({"params": {"agent.n_step": {"type": "int", "low": 2, "high": 3, "when": {"agent.target": "nstep"}}}},
     ["agent.n_step.when", "'agent.target'", "not a parameter"]),
    ({"params": {"agent.target": {"type": "categorical", "choices": ["td", "nstep"]},
                 "agent.n_step": {"type": "int", "low": 2, "high": 3, "when": {"agent.target": "mc3"}}}},
     ["agent.target = 'mc3'", "choices"]),
    ({"params": {"train.total_steps": {"type": "int", "low": 100, "high": 200}}}, ["budget sets train.total_steps"]),
    ({"objective": {"metric": "steps_to"}}, ["steps_to needs a threshold"]),
    ({"objective": {"metric": "fastest"}}, ["objective.metric", "'fastest'", "steps_to"]),
    ({"sampler": "grid"}, ["sampler = 'grid'", "tpe"]),
    ({"pruner": "hyperband"}, ["pruner = 'hyperband'", "median", "halving"]),
    ({"budget": {"total_steps": 0}}, ["budget.total_steps", "0"]),
    ({"surprise": 1}, ["unknown key 'surprise'"]),
    ({"params": {"env.kwargs.gravity": {"type": "float", "low": 1.0, "high": 2.0}}},
     ["params.env.kwargs.gravity", "low 1.0", "gravity"]),
])
def test_bad_spaces_are_told_in_words_before_any_trial_runs(tmp_path, change, words):
    out = tmp_path / "search"
    with pytest.raises(ConfigError) as err:
        prepare("cartpole", write_space(tmp_path, {**TINY, **change}), out)
    for w in words:
        assert w in str(err.value), (w, str(err.value))
    assert not (out / "trials").exists() and not (out / "tune.db").exists()


def test_a_storage_that_cannot_be_opened_is_told_before_any_trial_runs(tmp_path):
    space = write_space(tmp_path, TINY)
    for url in ("sqlite:////no/such/folder/tune.db", "nosuchdb://u:secret@host/db"):
        with pytest.raises(ConfigError) as err:
            prepare("cartpole", space, tmp_path / "search", storage=url)
        assert "--storage" in str(err.value) and "cannot open it" in str(err.value)
        assert "secret" not in str(err.value)
    assert not (tmp_path / "search" / "trials").exists()


def test_a_storage_url_holds_the_study_that_another_folder_continues(tmp_path):
    """--storage: the study lives in the database the URL names, not in OUT/tune.db; a second tune folder (another
    machine's, say) given the same URL and study name continues it, and each folder keeps its own trial runs."""
    url, space = f"sqlite:///{tmp_path / 'shared.db'}", write_space(tmp_path, TINY)
    first = prepare("cartpole", space, tmp_path / "a", overrides=FAST, storage=url, study_name="shared")
    search(first, 1)
    assert not (tmp_path / "a" / "tune.db").exists()
    second = prepare("cartpole", space, tmp_path / "b", overrides=FAST, storage=url, study_name="shared")
    assert second.resumed
    search(second, 2)
    trials = optuna.load_study(study_name="shared", storage=url).get_trials()
    assert [t.state.name for t in trials] == ["COMPLETE", "COMPLETE"]
    assert (tmp_path / "a" / "trials" / "0000" / "summary.json").exists()
    assert (tmp_path / "b" / "trials" / "0001" / "summary.json").exists()


def test_a_changed_space_does_not_continue_the_old_study(tmp_path):
    out = tmp_path / "search"
    prepare("cartpole", write_space(tmp_path, TINY), out)
    other = {**TINY, "params": {"agent.lr": {"type": "float", "low": 1.0e-4, "high": 4.0e-3, "log": True}}}
    with pytest.raises(ConfigError, match="another search space"):
        prepare("cartpole", write_space(tmp_path, other, "other.yaml"), out)


def test_cli_tune_then_report_draws_the_search(tmp_path):
    runner = CliRunner()
    out = tmp_path / "search"
    shipped = resources.files("dqnlab") / "spaces" / "cartpole-tiny.yaml"
    res = runner.invoke(app, ["tune", "cartpole", "--space", "cartpole-tiny", "--trials", "2", "--out", str(out),
                              "--set", "train.eval_episodes=3"])
    assert res.exit_code == 0, res.output
    assert "trial 0: complete" in res.output and "best: trial" in res.output and "best.yaml" in res.output
    res = runner.invoke(app, ["report", str(out)])
    assert res.exit_code == 0, res.output
    for png in ("tune_history.png", "tune_importance.png", "tune_slices.png"):
        assert (out / "plots" / png).stat().st_size > 1000
    html = (out / "report.html").read_text()
    assert "<h2>Search</h2>" in html and "parameter importances" in html and "best.yaml" in html
    bad = runner.invoke(app, ["tune", "cartpole", "--space", str(tmp_path / "none.yaml"), "--out", str(out)])
    assert bad.exit_code == 2 and "no such file" in bad.output and "lunarlander" in bad.output
    bad = runner.invoke(app, ["tune", "cartpole", "--space", str(shipped), "--backend", "slurm"])
    assert bad.exit_code == 2 and "'local', 'ray'" in bad.output


def test_shipped_spaces_fit_their_presets():
    folder = resources.files("dqnlab") / "spaces"
    from dqnlab.tune.space import check_space, read_space

    bases = {"lunarlander.yaml": "lunarlander", "crowdnav.yaml": "crowdnav", "cartpole-tiny.yaml": "cartpole"}
    names = sorted(p.name for p in folder.iterdir() if p.name.endswith(".yaml"))
    assert set(bases) <= set(names)
    for name in names:
        check_space(read_space(str(folder / name)), load_config(bases[name]).model_dump(mode="json"), name)


def test_timeout_starts_no_trial_after_it(tmp_path):
    out = tmp_path / "search"
    result = search(prepare("cartpole", write_space(tmp_path, TINY), out, overrides=FAST), 5, timeout_s=0)
    assert frozen(out) == [] and result.outputs["trials"] == 0 and not (out / "best.yaml").exists()


def test_two_local_workers_share_one_study(tmp_path):
    space = {**TINY, "budget": {"total_steps": 1000, "seeds": 1, "eval_every": 500}}
    out = tmp_path / "search"
    result = search(prepare("cartpole", write_space(tmp_path, space), out, overrides=FAST), 3, workers=2)
    trials = frozen(out)
    assert len(trials) >= 3 and all(t.state.name == "COMPLETE" for t in trials)
    assert len({t.user_attrs["pid"] for t in trials}) == 2  # each worker a process of its own
    assert len({t.params["agent.lr"] for t in trials}) == len(trials)  # workers sample apart
    assert not result.interrupted


def test_the_curve_reports_each_objective_as_it_runs():
    def curve(metric, **objective):
        space = parse_space({**TINY, "objective": {"metric": metric, **objective},
                             "budget": {"total_steps": 4000, "seeds": 2, "eval_every": 1000}})
        from dqnlab.tune.trial import Curve

        return Curve(space, 1000)

    c = curve("final")
    assert c.update([10.0, 30.0]) == (1000, 20.0)
    assert c.update([5.0, None]) == (2000, 17.5)  # a seed not evaluated (stopped) holds its last value
    c = curve("best")
    c.update([10.0, 30.0])
    assert c.update([5.0, 40.0]) == (2000, 25.0)
    c = curve("auc")
    c.update([10.0, 30.0])
    assert c.update([20.0, 50.0]) == (2000, 27.5)
    c = curve("steps_to", threshold=25.0)
    assert c.update([10.0, 30.0]) == (1000, 2507.5)  # not reached yet: the budget, 4000, + 15 short of 25
    assert c.update([26.0, 0.0]) == (2000, 1500.0)  # reached at 2000 and at 1000; a later drop changes nothing
    near, far = curve("steps_to", threshold=25.0), curve("steps_to", threshold=25.0)
    near.update([20.0, 24.0])
    far.update([-5.0, 0.0])  # best so far: 0 and 0, 25 short each
    assert near.update([5.0, 10.0]) == (2000, 4003.0)  # each seed's best so far: 5 and 1 short
    assert far.update([0.0, 0.0]) == (2000, 4025.0)  # so the pruner ranks the near trial above the far one
    reached = curve("steps_to", threshold=25.0)
    reached.update([30.0, 30.0])
    assert reached.update([0.0, 0.0])[1] == 1000 < near.update([5.0, 10.0])[1]  # and a reached one above both


def test_seed_values_read_the_run_folder(tmp_path):
    from dqnlab.tune.trial import seed_value

    (tmp_path / "summary.json").write_text(json.dumps({"final_eval_mean": 3.0, "best_eval_mean": 7.0}))
    (tmp_path / "evals.csv").write_text("step,mean\n1000,1.0\n2000,7.0\n3000,3.0\n")

    def value(metric, **objective):
        return seed_value(tmp_path, parse_space({**TINY, "objective": {"metric": metric, **objective}}))

    assert (value("final"), value("best"), value("auc")) == (3.0, 7.0, pytest.approx(11 / 3))
    assert value("steps_to", threshold=5) == 2000 and value("steps_to", threshold=50) == 2000  # the budget


def test_a_base_file_gives_a_best_file_in_full(tmp_path):
    base = tmp_path / "mine.yaml"
    base.write_text("extends: cartpole\nname: mine\nagent:\n  gamma: 0.97\n")
    out = tmp_path / "search"
    space = {**TINY, "budget": {"total_steps": 1000, "seeds": 1, "eval_every": 500}}
    search(prepare(str(base), write_space(tmp_path, space), out, overrides=FAST), 1)
    (t,) = frozen(out)
    best = load_config(str(out / "best.yaml"))
    assert best.agent.lr == t.params["agent.lr"] and best.agent.gamma == 0.97 and best.name == "mine-tuned"


def test_seeds_the_stack_does_not_take_train_one_after_another(tmp_path):
    space = {**TINY, "budget": {"total_steps": 1000, "seeds": 2, "eval_every": 500}}
    out = tmp_path / "search"
    search(prepare("cartpole", write_space(tmp_path, space), out, overrides=[*FAST, "net.noisy=true"]), 1)
    (t,) = frozen(out)
    folder = out / "trials" / "0000"
    assert t.state.name == "COMPLETE" and t.user_attrs["kind"] == "runs"
    assert not (folder / "population.json").exists()
    assert all((folder / f"seed_{s}" / "summary.json").is_file() for s in (0, 1))
    first = [float(r["mean"]) for r in _rows(folder / "seed_0" / "evals.csv")]
    reported = list(t.intermediate_values.values())  # the first seed's best evaluation so far, as they came
    assert reported and reported == pytest.approx([max(first[: k + 1]) for k in range(len(reported))], rel=1e-5)


def test_the_on_eval_seam_of_a_population_stops_every_member(tmp_path):
    from dqnlab.population.members import with_seeds
    from dqnlab.population.run import train_population

    cfg = load_config("cartpole", ["train.total_steps=2000", "train.eval_every=500", *FAST])
    calls = []
    early = cfg.model_copy(update={"seed": 2, "train": cfg.train.model_copy(update={"total_steps": 500})})

    def on_eval(step, means):
        calls.append(means)
        return "enough" if len(calls) == 2 else None

    pop = train_population([*with_seeds(cfg, [0, 1]), early], tmp_path / "pop", progress=False, on_eval=on_eval)
    assert len(calls) == 2 and [len(m) for m in calls] == [3, 3]
    assert None not in calls[0] and None not in calls[1][:2] and calls[1][2] is None  # seed 2 ended at 500
    for m in pop.members[:2]:
        assert m["summary"]["stop_reason"] == "enough" and m["summary"]["status"] == "finished"
        assert m["summary"]["env_steps"] < 2000
    assert pop.members[2]["summary"]["stop_reason"] != "enough"
