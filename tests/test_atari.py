"""Atari through ale-py: the DQN papers' preprocessing, single-frame replay on real frames, a short Pong run end to
end (train, checkpoint, resume, evaluate, record)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("ale_py")
pytest.importorskip("cv2")

from dqnlab.config import ConfigError, load_config  # noqa: E402
from dqnlab.envs import make_env, make_vec_env  # noqa: E402
from dqnlab.replay import UniformReplay  # noqa: E402
from dqnlab.training.parts import make_replay  # noqa: E402
from dqnlab.training.rewards import make_transform  # noqa: E402

SHORT = ["train.device=cpu", "replay.capacity=3000", "train.learning_starts=300", "train.eval_episodes=1",
         "train.checkpoint_every_episodes=0"]


def test_preprocessing_gives_4_stacked_84x84_grey_frames():
    cfg = load_config("atari-pong")
    assert cfg.env.atari.frame_skip == 4 and cfg.net.cnn == "nature" and cfg.agent.double and \
        cfg.agent.loss == "huber"
    env = make_env(cfg.env)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (4, 84, 84) and obs.dtype == np.uint8 and env.action_space.n == 6
        assert all(np.array_equal(obs[0], obs[i]) for i in range(4))  # reset padding: the first frame repeated
        seen = [obs]
        for _ in range(40):
            obs, reward, *_ = env.step(env.action_space.sample())
            seen.append(obs)
        np.testing.assert_array_equal(seen[-1][:3], seen[-2][1:])  # a stack moves on by one frame a step
        assert 0 < obs.mean() < 255 and not np.array_equal(seen[-1][3], seen[0][3])
    finally:
        env.close()


def test_replay_rebuilds_real_pong_stacks_over_autoresets():
    # 80 emulator frames per episode = 20 agent steps: many truncations and autoresets in 150 steps
    cfg = load_config("atari-pong", ["env.num_envs=2", "env.kwargs={max_episode_steps: 80}"])
    envs = make_vec_env(cfg.env)
    plain = UniformReplay(400, (4, 84, 84), np.uint8, 0.99)
    framed = make_replay(cfg.model_copy(update={"replay": cfg.replay.model_copy(update={"capacity": 400})}),
                         (4, 84, 84), np.uint8, num_envs=2)
    assert framed.frames is not None
    obs, _ = envs.reset(seed=0)
    prev_done = np.zeros(2, dtype=bool)
    rng = np.random.default_rng(0)
    truncations = 0
    for _ in range(150):
        actions = rng.integers(0, 6, 2)
        next_obs, reward, term, trunc, _ = envs.step(actions)
        valid = ~prev_done
        for b in (plain, framed):
            b.add(obs[valid], actions[valid], reward[valid].astype(np.float32), next_obs[valid], term[valid],
                  trunc[valid])
        truncations += int(trunc.sum())
        prev_done, obs = term | trunc, next_obs
    envs.close()
    assert truncations >= 10 and framed.size == plain.size
    idx = np.arange(framed.size)
    got_obs, got_next = framed.frames.get(idx)
    np.testing.assert_array_equal(got_obs, plain.obs[idx])
    np.testing.assert_array_equal(got_next, plain.next_obs[idx])
    assert framed.frames.written < 1.3 * framed.size  # about one new frame per transition, not 8


def test_reward_clipping_and_the_life_loss_terminal_are_learned_only():
    cfg = load_config("atari-breakout")
    assert cfg.env.atari.terminal_on_life_loss
    learned = make_transform(cfg.env)
    term = np.zeros(2, dtype=bool)
    valid = np.ones(2, dtype=bool)

    def step(reward, lives, valid=valid):
        return SimpleNamespace(reward=np.asarray(reward), terminated=term, valid=valid, infos={"lives": lives},
                               next_obs=None)

    r, t = learned(step([4.0, 0.0], np.array([5, 5])))
    assert r.tolist() == [1.0, 0.0] and not t.any()
    r, t = learned(step([-2.0, 7.0], np.array([4, 5])))
    assert r.tolist() == [-1.0, 1.0] and t.tolist() == [True, False]
    # the step after a game over is a reset (not valid): lives jump back up, nothing is terminal
    r, t = learned(step(np.zeros(2), np.array([5, 5]), np.array([False, True])))
    assert not t.any()


def test_an_unknown_atari_game_names_the_field():
    with pytest.raises(ConfigError, match="env.id"):
        make_env(load_config("atari-pong", ["env.id=ALE/NoSuchGame-v5"]).env)


@pytest.mark.slow
def test_a_short_pong_run_trains_checkpoints_resumes_evaluates_and_records(tmp_path):
    import imageio.v3 as iio

    import dqnlab
    from dqnlab.record import record_run
    from dqnlab.training.run import resume, run

    cfg = load_config("atari-pong", [*SHORT, "train.total_steps=1200", "train.eval_every=1200"])
    paused = run(cfg, tmp_path / "pong", progress=False, pause_at=600)
    assert paused.summary["status"] == "interrupted"
    s = resume(tmp_path / "pong", progress=False).summary
    assert s["status"] == "finished" and s["env_steps"] >= 1200 and s["gradient_steps"] > 100
    assert -21 <= s["final_eval_mean"] <= 21 and s["resumes"] == 1
    result = dqnlab.evaluate(tmp_path / "pong", episodes=1)
    assert -21 <= result.mean <= 21 and result.lengths[0] > 100
    rec = record_run(tmp_path / "pong", tmp_path / "pong.mp4", max_steps=60)
    assert iio.imread(tmp_path / "pong.mp4", plugin="FFMPEG").shape == (61, 210, 160, 3) and rec.frames == 61
