"""benchmarks/crowdnav_agents.py's store: a table built over sessions keeps the runs whose folders are gone, and a
run folder that is there replaces its line."""

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).parents[1] / "benchmarks" / "crowdnav_agents.py"


def _script():
    spec = importlib.util.spec_from_file_location("crowdnav_agents", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _eval(success, episodes=500, step=None):
    d = {"episodes": episodes, "success_rate": success, "collision_rate": round(1 - success, 3),
         "timeout_rate": 0.0, "mean_time_to_goal_s": 12.0}
    return d if step is None else {**d, "step": step}


def _run(folder: Path, seed: int, status: str, success: float) -> None:
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"status": status, "seed": seed, "env_steps": 1000,
                                                     "train_wall_s": 5.0}))
    (folder / "test-final.json").write_text(json.dumps({**_eval(success), "lengths": [40, 52], "infos": {"a": [1]}}))
    (folder / "test-best.json").write_text(json.dumps(_eval(success, step=500)))


def test_the_store_keeps_gone_runs_and_takes_new_ones(tmp_path):
    mod = _script()
    store = tmp_path / "store.jsonl"
    old = {"variant": "rainbow", "seed": 0, "env_steps": 9, "train_wall_s": 1.0, "final": _eval(0.8),
           "best": _eval(0.8, step=1), "tabled": "2026-01-01"}
    stale = {**old, "variant": "dqn", "seed": 1}
    short = {**old, "variant": "rainbow", "seed": 1, "final": _eval(0.9, episodes=100),
             "best": _eval(0.9, episodes=100, step=1)}
    store.write_text("".join(json.dumps(r) + "\n" for r in (old, stale, short)))
    out = tmp_path / "out"
    _run(out / "dqn" / "seed_1", 1, "finished", 0.5)  # replaces the stale line
    _run(out / "dqn" / "seed_2", 2, "running", 0.1)  # not finished: not tabled
    records = mod.gather(out, 500, store)
    assert [(r["variant"], r["seed"]) for r in records] == [("dqn", 1), ("rainbow", 0)]
    assert records[0]["final"]["success_rate"] == 0.5 and records[1] == old
    kept = [json.loads(line) for line in store.read_text().splitlines()]
    assert {(r["variant"], r["seed"]) for r in kept} == {("dqn", 1), ("rainbow", 0), ("rainbow", 1)}
    # the store keeps an evaluation's numbers; its per-episode lists stay in the run folder
    assert [r["final"] for r in kept if r["variant"] == "dqn"] == [_eval(0.5)]
    rows, means = mod.table(records)
    assert rows[0].startswith("| dqn | 1 | 1,000 | 5 | 0.500 / 0.500 / 0.000 | 12.0 | 500 |")
    assert means[1].startswith("| rainbow | preset `crowdnav-rainbow`") and "| 1 | 0.800 (0.800-0.800) |" in means[1]
    assert means[1].endswith("| 12.0 (12.0-12.0) |")


def test_the_store_holds_every_published_run():
    """Every line of the published table has its line in the committed store, so the table can be rebuilt."""
    mod = _script()
    records = mod.load_store(mod.STORE)
    results = (SCRIPT.parent / "RESULTS.md").read_text().split(mod.SECTION, 1)[1].split("\n## ", 1)[0]
    rows = [line for line in results.splitlines() if line.count("|") == 10 and not line.startswith("| variant")
            and not line.startswith("|---")]
    assert rows and len(rows) == len([r for r in records.values() if r["variant"] in mod.VARIANTS])
    assert mod.table(mod.ordered(records.values()))[0] == rows
    # the hand-kept note on how the runs were made is the one published
    assert " ".join(mod.NOTE.read_text().split()) in " ".join(results.split())


def test_a_variant_is_summed_up_by_its_median_and_range():
    mod = _script()
    assert mod._span([0.8, 0.5, 0.9]) == "0.800 (0.500-0.900)"
    assert mod._span([14.62, None, float("nan"), 15.96], 1) == "15.3 (14.6-16.0)"
    assert mod._span([None]) == "-"


def test_train_runs_the_seeds_at_most_jobs_at_a_time_and_stops_on_a_failure(tmp_path):
    import subprocess
    import sys

    import pytest

    mod = _script()
    # each command holds a file of its own while it runs; each looks how many such files there are
    hold = ("import pathlib, sys, time; d = pathlib.Path(sys.argv[1]); me = d / sys.argv[2]; me.touch(); "
            "time.sleep(0.3); print(len(list(d.glob('run*'))), file=open(d / ('seen' + sys.argv[2]), 'w')); "
            "me.unlink(); sys.exit(int(sys.argv[3]))")
    cmds = [[sys.executable, "-c", hold, str(tmp_path), f"run{i}", "0"] for i in range(4)]
    mod._run_all(cmds, 2)
    seen = [int((tmp_path / f"seenrun{i}").read_text()) for i in range(4)]
    assert max(seen) == 2 and len(seen) == 4
    fail = [[sys.executable, "-c", hold, str(tmp_path), "runbad", "3"],
            *[[sys.executable, "-c", hold, str(tmp_path), f"runlate{i}", "0"] for i in range(3)]]
    with pytest.raises(subprocess.CalledProcessError):
        mod._run_all(fail, 1)
    assert not list(tmp_path.glob("seenrunlate*"))  # nothing started after the failure
