"""Demonstrations from CrowdNav's reference planners (``dqnlab.envs.crowdnav.demos``): the episodes the planner
plays on its own (``planners.run_episodes``), seen through the env's observations; and a run that stores them in
its replay before it starts (``replay.demonstrations``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dqnlab.envs.crowdnav import CrowdNavEnv, demos, planners


def _episodes(stream) -> list[dict]:
    """Per episode of the stream, in order: its return, actions and observations. A batch's worlds each play
    one episode; the next batch starts once they all have ended."""
    done: list[dict] = []
    batch: list[dict] = []
    for st in stream:
        if not batch:
            batch = [{"ret": 0.0, "actions": [], "obs": [], "ended": False} for _ in st["valid"]]
        for i in np.flatnonzero(st["valid"]):
            e = batch[i]
            e["ret"] += float(st["reward"][i])
            e["actions"].append(int(st["actions"][i]))
            e["obs"].append(st["obs"][i].copy())
            e["ended"] = bool(st["terminated"][i] or st["truncated"][i])
        if all(e["ended"] for e in batch):
            done += batch
            batch = []
    assert not batch
    return done


def test_demonstrations_are_the_planners_own_episodes_seen_as_the_env_sees_them():
    eps = _episodes(demos.steps("clairvoyant", 6, seed=321, batch=3))
    assert len(eps) == 6 and all(e["ended"] for e in eps)
    alone = planners.run_episodes("clairvoyant", 6, seed=321, batch=3)
    np.testing.assert_allclose([e["ret"] for e in eps], alone["returns"], rtol=0, atol=1e-5)
    assert [len(e["actions"]) for e in eps] == alone["lengths"]
    for j in (0, 4):  # the same actions in a single env reset with the episode's seed: the same observations
        env = CrowdNavEnv()
        obs, _ = env.reset(seed=321 + j)
        for t, a in enumerate(eps[j]["actions"]):
            np.testing.assert_array_equal(obs, eps[j]["obs"][t])
            obs, *_ = env.step(a)


def test_demonstrations_carry_masks_where_the_env_gives_them_and_refuse_bad_arguments():
    first = next(demos.steps("straight", 2, seed=5, scenario="room", mask_wall_turns=True))
    assert first["next_mask"].shape == (2, 21) and first["next_mask"].dtype == bool
    assert "next_mask" not in next(demos.steps("straight", 2, seed=5))
    with pytest.raises(ValueError, match=r"planner = 'oracle': allowed are 'clairvoyant', 'cv-mpc'"):
        next(demos.steps("oracle", 2, seed=5))
    with pytest.raises(ValueError, match=r"episodes = 0: must be a whole number of at least 1"):
        next(demos.steps("straight", 0, seed=5))
    with pytest.raises(ValueError, match=r"robot_visible = True"):
        next(demos.steps("clairvoyant", 2, seed=5, robot_visible=True))


# ---------------------------------------------------------------- a run that learns from them


def _cfg(*extra: str, seed: int = 0):
    from dqnlab.config import load_config

    return load_config("crowdnav", ["env.num_envs=4", "train.total_steps=400", "train.learning_starts=200",
                                    "train.eval_every=100000", "train.eval_episodes=3", "replay.capacity=5000",
                                    "explore.steps=400", "net.hidden=[32]", *extra], seed)


def test_a_new_run_stores_its_demonstrations_before_its_first_step(tmp_path):
    import json

    from dqnlab.training import loop
    from dqnlab.training.demos import demo_seed
    from dqnlab.training.parts import assemble

    (tmp_path / "r").mkdir()
    parts = assemble(_cfg("replay.demonstrations=5"), tmp_path / "r", progress=False)
    loop.start(parts)
    said = json.loads((tmp_path / "r" / "demonstrations.json").read_text())
    alone = planners.run_episodes("clairvoyant", 5, seed=demo_seed(0), batch=64)
    assert said["episodes"] == 5 and said["transitions"] == sum(alone["lengths"]) == len(parts.replay)
    assert said["mean_return"] == pytest.approx(np.mean(alone["returns"]), abs=1e-5)
    assert said["success_rate"] == pytest.approx(np.mean(alone["infos"]["success"]))
    assert parts.c.env_steps == 0  # the planner's steps are not the run's
    # 3-step returns folded as the run's own: a window of 3 rewards, discounted 0.99^3, until the episode's end
    i = 0
    assert parts.replay.discount[i] == pytest.approx(0.99**3)
    ended = sum(np.asarray(alone["infos"]["timeout"]) == 0)  # a goal or a collision: each window's 3 terminal
    assert parts.replay.terminated[: len(parts.replay)].sum() == 3 * ended


def test_demonstrations_change_only_the_replay_and_survive_a_resume(tmp_path):
    import json

    from dqnlab.training.log import read_csv
    from dqnlab.training.run import resume, run

    # before learning starts the run acts as the run without them: they draw nothing from its generators
    quiet = ["train.learning_starts=100000"]
    plain = run(_cfg(*quiet), tmp_path / "plain", progress=False).run_dir
    shown = run(_cfg(*quiet, "replay.demonstrations=3"), tmp_path / "shown", progress=False).run_dir
    assert not (plain / "demonstrations.json").exists() and (shown / "demonstrations.json").exists()
    strip = [{k: v for k, v in r.items() if "wall" not in k} for r in read_csv(plain / "metrics.csv")]
    assert strip == [{k: v for k, v in r.items() if "wall" not in k} for r in read_csv(shown / "metrics.csv")]
    # paused and resumed, the replay it saved brings them back, stored once
    first = run(_cfg("replay.demonstrations=3"), tmp_path / "parts", progress=False, pause_at=240)
    assert first.summary["status"] == "interrupted"
    end = resume(tmp_path / "parts", progress=False).summary
    n = json.loads((shown / "demonstrations.json").read_text())["transitions"]
    at_start, at_end = (np.load(last(tmp_path / "parts", k) / "replay.npz", allow_pickle=False) for k in (0, -1))
    np.testing.assert_array_equal(at_end["obs"][:n], at_start["obs"][:n])
    size = int(at_end["pos_size"][1])
    # every env step stored but the 3-step windows open at the end, and those the pause cut (the resume starts
    # new episodes): at most 2 a copy each time; a second store of the demonstrations would add n more
    assert end["env_steps"] + n - 2 * 4 * 2 <= size <= end["env_steps"] + n


def last(run_dir: Path, k: int) -> Path:
    return sorted((run_dir / "checkpoints").glob("step_*"))[k]


def test_population_members_store_their_own_demonstrations(tmp_path):
    import json

    from dqnlab.population.run import train_population

    cfgs = [_cfg("replay.demonstrations=2", seed=s) for s in (0, 1)]
    result = train_population(cfgs, tmp_path / "pop", progress=False)
    said = [json.loads((Path(m["dir"]) / "demonstrations.json").read_text()) for m in result.members]
    assert [d["episodes"] for d in said] == [2, 2] and said[0]["first_seed"] != said[1]["first_seed"]


def test_demonstrations_are_refused_in_words_where_no_planner_can_give_them(tmp_path):
    from dqnlab.config import ConfigError, load_config
    from dqnlab.training.run import check_config, run

    with pytest.raises(ConfigError, match=r"replay.demonstrations needs an environment with reference planners.*"
                                          r"env.id = 'CartPole-v1' has none"):
        check_config(load_config("cartpole", ["replay.demonstrations=5"]))
    with pytest.raises(ConfigError, match=r"replay.demonstrator = 'oracle': allowed for dqnlab/CrowdNav-v0 are "
                                          r"'clairvoyant', 'cv-mpc', 'straight', 'stand'"):
        check_config(load_config("crowdnav", ["replay.demonstrations=5", "replay.demonstrator=oracle"]))
    with pytest.raises(ConfigError, match=r"replay.demonstrations"):
        load_config("crowdnav", ["replay.demonstrations=-1"])
    # before the run starts, not at its first step: the clairvoyant planner cannot foresee pedestrians who react
    visible = load_config("crowdnav", ["replay.demonstrations=5", "env.kwargs.robot_visible=true"])
    with pytest.raises(ConfigError, match=r"replay.demonstrator = 'clairvoyant' cannot play in env.kwargs = .*"
                                          r"robot_visible = True: the pedestrians' future then depends on the robot"):
        run(visible, tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").iterdir())  # nothing written
    check_config(load_config("crowdnav", ["replay.demonstrations=5", "env.kwargs.robot_visible=true",
                                          "replay.demonstrator=cv-mpc"]))
