"""``dqnlab record``: greedy episodes of a trained run, rendered as ``rgb_array`` and written as a GIF or an MP4.

Every environment that renders ``rgb_array`` works (CartPole, MountainCar, Acrobot, LunarLander, QWOP, CrowdNav,
Atari...). A recording holds the first frame of each episode and one frame after every action, so an episode of
n steps gives n + 1 frames, in the GIF and the MP4 alike. Both are written by the ffmpeg that imageio-ffmpeg
ships: the GIF with a palette made for the recording (ffmpeg's palettegen / paletteuse), every frame kept (Pillow,
imageio's own GIF writer, would merge a frame identical to the one before it); the MP4 in H.264.
``<file>.json`` beside it says what was recorded: the checkpoint, the seeds, each episode's return and
length.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from dqnlab.config import ConfigError
from dqnlab.io import atomic_write_text

FORMATS = (".gif", ".mp4")
GIF_MAX_FPS = 50.0  # browsers slow GIF frames shorter than 20 ms down to 100 ms


@dataclass
class Recording:
    path: str
    frames: int
    fps: float
    source: str
    seeds: list[int]
    epsilon: float = 0.0
    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    checkpoint: str | None = None  # the checkpoint folder (or best.safetensors) the policy came from
    step: int | None = None  # the env step its weights were saved at


def _fps(env, fps: float | None, frame_skip: int) -> float:
    """``fps``, or the env's own pace: its render_fps over the frames each agent step skips (Atari: 4)."""
    if fps is not None:
        return float(fps)
    return float(env.metadata.get("render_fps") or 30) / frame_skip


def record_run(run_dir: str | Path, out: str | Path | None = None, episodes: int = 1, seed: int | None = None,
               best: bool = False, fps: float | None = None, max_steps: int | None = None,
               epsilon: float | None = None, checkpoint: str | int | None = None) -> Recording:
    """Render ``episodes`` episodes of the run's policy (seeds ``seed``, ``seed + 1``, ...; default apart from
    training's) into ``out`` (default ``run_dir/recording.gif``), and write ``<out>.json`` beside it. The policy
    acts as in its evaluations: greedy, or with ``explore.eval_epsilon`` (``epsilon`` overrides it).
    ``checkpoint``: "last" (default), "best" (also ``best``) or the env step of a checkpoint kept."""
    from dqnlab.agent.masking import random_legal
    from dqnlab.envs import make_env
    from dqnlab.envs.masks import single_mask
    from dqnlab.training.evaluate import eval_seed, load_policy

    # rgb_array needs no display; keeps SDL (pygame, which classic-control envs draw with) from looking for one
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    run_dir = Path(run_dir)
    path = run_dir / "recording.gif" if out is None else Path(out)
    if path.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out = {str(path)!r}: the file must end in .gif or .mp4")
    if episodes < 1:
        raise ConfigError(f"--episodes = {episodes}: must be >= 1")
    policy = load_policy(run_dir, best=best, checkpoint=checkpoint)
    cfg = policy.config
    first = eval_seed(cfg.seed, 777) if seed is None else int(seed)
    eps = cfg.explore.eval_epsilon if epsilon is None else float(epsilon)
    if not 0.0 <= eps <= 1.0:
        raise ConfigError(f"--epsilon = {eps}: must be in [0, 1]")
    rng = np.random.default_rng(first)
    try:
        env = make_env(cfg.env, render_mode="rgb_array")
    except ConfigError as err:
        raise ConfigError(f"{cfg.env.id} cannot render rgb_array frames, so it cannot be recorded ({err})") from None
    frames: list[np.ndarray] = []
    rec = Recording(path=str(path), frames=0, fps=0.0, source=policy.source, seeds=[], epsilon=eps,
                    checkpoint=policy.checkpoint, step=policy.step)
    try:
        skip = cfg.env.atari.frame_skip if cfg.env.atari is not None else 1  # a picture per agent step
        rec.fps = _fps(env, fps, skip)
        if path.suffix.lower() == ".gif":
            rec.fps = min(rec.fps, GIF_MAX_FPS)
        masked = cfg.env.action_mask != "off"  # the env's legal actions, where it gives them
        for i in range(episodes):
            obs, info = env.reset(seed=first + i)
            frames.append(_frame(env))
            total, steps, done = 0.0, 0, False
            while not done and (max_steps is None or steps < max_steps):
                mask = single_mask(env, info) if masked else None
                if mask is None:
                    action = int(policy(np.asarray(obs)[None])[0])
                else:
                    action = int(policy(np.asarray(obs)[None], mask[None])[0])
                if eps > 0 and rng.random() < eps:
                    action = (int(rng.integers(policy.n_actions)) if mask is None
                              else int(random_legal(mask[None], rng.random(1))[0]))
                obs, reward, terminated, truncated, info = env.step(action)
                frames.append(_frame(env))
                total += float(reward)
                steps += 1
                done = terminated or truncated
            rec.seeds.append(first + i)
            rec.returns.append(total)
            rec.lengths.append(steps)
    finally:
        env.close()
    rec.frames = len(frames)
    _write(path, frames, rec.fps)
    atomic_write_text(path.with_suffix(path.suffix + ".json"), json.dumps(asdict(rec), indent=2) + "\n")
    return rec


def _frame(env) -> np.ndarray:
    frame = env.render()
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[2] not in (3, 4):
        raise ConfigError(f"{env.spec.id if env.spec else env}: render() gave {type(frame).__name__} "
                          f"{getattr(frame, 'shape', '')}, not an RGB image; it cannot be recorded")
    return np.ascontiguousarray(frame[..., :3], dtype=np.uint8)


def _write(path: Path, frames: list[np.ndarray], fps: float) -> None:
    """Write to a temporary name beside ``path``, then rename: an interrupted recording leaves the old file."""
    try:
        import imageio_ffmpeg
    except ImportError as err:
        raise ConfigError(f"--out {path.name}: recording needs imageio-ffmpeg ({err})") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    h, w = frames[0].shape[:2]
    gif = path.suffix.lower() == ".gif"
    if not gif and (h % 2 or w % 2):  # H.264 in yuv420p needs even sides
        frames = [np.pad(f, ((0, h % 2), (0, w % 2), (0, 0))) for f in frames]
        h, w = h + h % 2, w + w % 2
    if gif:
        opts = {"codec": "gif", "pix_fmt_out": "pal8",
                "output_params": ["-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse", "-loop", "0"]}
    else:
        opts = {"codec": "libx264", "pix_fmt_out": "yuv420p", "quality": 7}
    writer = imageio_ffmpeg.write_frames(str(tmp), (w, h), fps=fps, pix_fmt_in="rgb24", macro_block_size=1,
                                         ffmpeg_log_level="error", **opts)
    try:
        writer.send(None)
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
    except (OSError, RuntimeError) as err:
        tmp.unlink(missing_ok=True)
        raise ConfigError(f"--out {path.name}: ffmpeg could not write it ({err})") from None
    tmp.replace(path)
