"""dqnlab record: greedy episodes of a trained run written as GIF or MP4, for every shipped kind of environment."""

from __future__ import annotations

import json

import imageio.v3 as iio
import pytest
from typer.testing import CliRunner

from dqnlab.cli import app
from dqnlab.config import ConfigError, load_config
from dqnlab.record import record_run
from dqnlab.training.run import run

NO_STOP = ["train.eval_every=0", "train.stop_threshold=null", "train.stop_after_evals=null"]


@pytest.fixture(scope="module")
def cartpole_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "cartpole"
    run(load_config("cartpole", ["train.total_steps=3000", *NO_STOP]), out, progress=False)
    return out


def _gif_frames_and_ms(path):
    from PIL import Image

    with Image.open(path) as im:
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
    return len(durations), sum(durations)


def test_gif_frame_count_matches_the_episode(cartpole_run):
    """n steps give n + 1 frames (the reset's, then one per action) at 50 fps: the GIF lasts (n + 1) x 20 ms."""
    result = CliRunner().invoke(app, ["record", str(cartpole_run), "--seed", "5"])
    assert result.exit_code == 0, result.output
    gif = cartpole_run / "recording.gif"
    meta = json.loads((cartpole_run / "recording.gif.json").read_text())
    n = meta["lengths"][0]
    frames, ms = _gif_frames_and_ms(gif)
    assert meta["frames"] == n + 1 and meta["fps"] == 50 and ms == 20 * (n + 1)
    assert frames == n + 1 and iio.improps(gif).shape == (n + 1, 400, 600, 3)
    assert meta["seeds"] == [5] and meta["returns"][0] == n  # CartPole: 1 per step


def test_mp4_reads_back_with_every_frame(cartpole_run, tmp_path):
    rec = record_run(cartpole_run, tmp_path / "two.mp4", episodes=2, seed=0, max_steps=40)
    video = iio.imread(tmp_path / "two.mp4", plugin="FFMPEG")
    assert video.shape == (rec.frames, 400, 600, 3) and rec.frames == sum(rec.lengths) + 2
    assert rec.lengths == [min(n, 40) for n in rec.lengths] and len(rec.returns) == 2


def test_the_policy_acts_as_in_its_evaluations_or_with_the_epsilon_asked(cartpole_run, tmp_path):
    greedy = record_run(cartpole_run, tmp_path / "g.gif", episodes=3, seed=11)
    noisy = record_run(cartpole_run, tmp_path / "n.gif", episodes=3, seed=11, epsilon=1.0)
    assert greedy.epsilon == 0.0 and noisy.epsilon == 1.0
    assert sum(noisy.lengths) < sum(greedy.lengths) / 2  # random pushes drop the pole soon
    with pytest.raises(ConfigError, match="epsilon"):
        record_run(cartpole_run, tmp_path / "x.gif", epsilon=2.0)


def test_the_report_embeds_the_recording(cartpole_run):
    from dqnlab.report.html import write_report

    record_run(cartpole_run, max_steps=30)
    assert 'alt="recording" src="data:image/gif;base64,' in write_report(cartpole_run).read_text()


def test_bad_requests_name_the_option(cartpole_run, tmp_path):
    with pytest.raises(ConfigError, match=r"\.gif or \.mp4"):
        record_run(cartpole_run, tmp_path / "x.avi")
    result = CliRunner().invoke(app, ["record", str(tmp_path / "nothing")])
    assert result.exit_code != 0 and "not a run folder" in result.output


def test_a_loaded_policy_runs_on_the_runs_torch_threads(cartpole_run):
    """eval and record load the policy this way: with the run's train.torch_threads (1), not torch's default of
    one thread per core, which stalls on a machine whose other cores are busy."""
    import torch

    import dqnlab

    torch.set_num_threads(2)
    try:
        dqnlab.load(cartpole_run)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(1)


def test_crowdnav_is_recorded(tmp_path):
    cfg = load_config("cartpole", ["env.id=dqnlab/CrowdNav-v0", "env.num_envs=4", "train.total_steps=400",
                                   "train.learning_starts=100", *NO_STOP])
    run(cfg, tmp_path / "crowd", progress=False)
    rec = record_run(tmp_path / "crowd", tmp_path / "crowd.gif", max_steps=20)
    frames, ms = _gif_frames_and_ms(tmp_path / "crowd.gif")
    assert rec.frames == sum(rec.lengths) + 1 == frames
    assert ms == pytest.approx(rec.frames * 1000 / rec.fps, abs=10 * rec.frames)  # GIF delays: 10 ms units


def test_qwop_is_recorded(tmp_path):
    pytest.importorskip("Box2D")
    cfg = load_config("cartpole", ["env.id=dqnlab/QWOP-v0", "env.num_envs=1", "train.total_steps=300",
                                   "train.learning_starts=100", *NO_STOP])
    run(cfg, tmp_path / "qwop", progress=False)
    rec = record_run(tmp_path / "qwop", tmp_path / "qwop.gif", max_steps=25)
    assert iio.improps(tmp_path / "qwop.gif").shape[0] == rec.frames == rec.lengths[0] + 1 <= 26


TINY = ["train.total_steps=48", "train.learning_starts=16", "train.eval_every=0", "train.stop_threshold=null",
        "train.stop_after_evals=null", "train.stop_after_episodes=null", "train.max_episodes=null",
        "replay.capacity=500", "train.device=cpu", "env.num_envs=1", "train.checkpoint_every_episodes=0",
        "train.eval_episodes=1"]  # the run's closing evaluation: one episode, not the preset's ten Pong games


@pytest.mark.parametrize("preset", ["mountaincar", "acrobot", "lunarlander", "bipedal", "study1-qwop", "atari-pong"])
def test_every_shipped_kind_of_environment_records(preset, tmp_path):
    """Each shipped environment (classic control, Box2D, the discretized walker, QWOP's pixels, Atari), trained
    for a few steps, records 5 steps: 6 frames, the env's own picture size."""
    cfg = load_config(preset, TINY)
    if cfg.env.atari is not None:
        pytest.importorskip("ale_py")
    if cfg.env.id in ("LunarLander-v3", "BipedalWalker-v3", "dqnlab/QWOP-v0"):
        pytest.importorskip("Box2D")
    run(cfg, tmp_path / "run", progress=False)
    rec = record_run(tmp_path / "run", tmp_path / "r.mp4", max_steps=5)
    video = iio.imread(tmp_path / "r.mp4", plugin="FFMPEG")
    assert rec.frames == len(video) == 6 and video.shape[-1] == 3 and video.mean() > 0
