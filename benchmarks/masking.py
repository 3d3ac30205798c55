"""What action masking costs: training steps per second of one env with its masks read and used
(env.action_mask=auto) against the same env with them ignored (off); microseconds per gradient step with and
without the next states' masks in the target; CrowdNav's room vector env with and without mask_wall_turns.
Writes its section of benchmarks/RESULTS.md (not with --quick, which only shows that the script runs).

    .venv/bin/python benchmarks/masking.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from _results import publish  # noqa: E402

from dqnlab.agent.dqn import DQNAgent  # noqa: E402
from dqnlab.config import AgentConfig, NetConfig, load_config  # noqa: E402
from dqnlab.envs.crowdnav.vector import CrowdNavVectorEnv  # noqa: E402
from dqnlab.replay import Batch  # noqa: E402
from dqnlab.training.run import run  # noqa: E402

SECTION = "## Action masking: what it costs"
MASKED_CARTPOLE = "dqnlab-bench/MaskedCartPole-v1"


class AllLegalCartPole(gym.Wrapper):
    """CartPole-v1 whose info carries an all-legal action mask: every masking code path runs, nothing changes."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, "action_mask": np.ones(2, dtype=bool)}

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        return obs, r, term, trunc, {**info, "action_mask": np.ones(2, dtype=bool)}


def _register() -> None:
    if MASKED_CARTPOLE not in gym.registry:
        gym.register(MASKED_CARTPOLE, entry_point=lambda: AllLegalCartPole(gym.make("CartPole-v1").env),
                     max_episode_steps=500)


def training_steps_per_s(mask: str, steps: int, repeats: int) -> float:
    """Env steps per second of training (the cartpole preset, stop rules off) on the all-legal masked CartPole
    (a sync vector env of 8 copies), with env.action_mask = ``mask``; the best of ``repeats``."""
    cfg = load_config("cartpole", [f"env.id={MASKED_CARTPOLE}", f"env.action_mask={mask}",
                                   f"train.total_steps={steps}", "train.stop_threshold=null",
                                   "train.stop_after_evals=null", f"train.eval_every={steps}",
                                   "train.eval_episodes=2", f"train.learning_starts={min(1000, steps // 2)}"])
    best = 0.0
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as d:
            summary = run(cfg, Path(d) / "r", progress=False).summary
        best = max(best, summary["env_steps"] / summary["train_wall_s"])
    return best


def learn_us(masked: bool, head: str, n: int) -> float:
    """Microseconds per gradient step (batch 64, CartPole shapes, Double DQN), with or without next_mask."""
    agent = DQNAgent(AgentConfig(), NetConfig(hidden=[64, 64], head=head), (4,), 2)
    rng = np.random.default_rng(0)
    batch = Batch(obs=rng.normal(size=(64, 4)).astype(np.float32), action=rng.integers(0, 2, 64),
                  reward=np.ones(64, np.float32), discount=np.full(64, 0.99, np.float32),
                  terminated=np.zeros(64, bool), next_obs=rng.normal(size=(64, 4)).astype(np.float32),
                  weights=np.ones(64, np.float32), indices=np.arange(64),
                  next_mask=np.ones((64, 2), bool) if masked else None)
    for _ in range(max(20, n // 10)):
        agent.learn(batch)
    out = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            agent.learn(batch)
        out.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(out)


def crowdnav_steps_per_s(masked: bool, steps: int) -> float:
    """Env steps per second of CrowdNav's room (8 copies, 10 pedestrians), random legal actions."""
    env = CrowdNavVectorEnv(num_envs=8, scenario="room", mask_wall_turns=masked)
    _, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 21, size=(steps, 8))
    t = time.perf_counter()
    for k in range(steps):
        a = actions[k]
        if masked:  # the first legal action at or after the random one: no Python loop over copies
            m = info["action_mask"]
            a = (a[:, None] + np.arange(21)[None, :]) % 21
            a = a[np.arange(8), m[np.arange(8)[:, None], a].argmax(axis=1)]
        _, _, _, _, info = env.step(a)
    return steps * 8 / (time.perf_counter() - t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes, nothing written")
    args = parser.parse_args()
    torch.set_num_threads(1)
    _register()
    steps, repeats, n, cn_steps = (2000, 1, 100, 50) if args.quick else (30000, 3, 1000, 2000)
    train = {m: training_steps_per_s(m, steps, repeats) for m in ("off", "auto")}
    print(f"training: {train}", flush=True)
    learn = {(h, m): learn_us(m, h, n) for h in ("shared", "dueling") for m in (False, True)}
    print(f"learn us: {learn}", flush=True)
    crowd = {m: crowdnav_steps_per_s(m, cn_steps) for m in (False, True)}
    print(f"crowdnav: {crowd}", flush=True)
    if args.quick:
        return
    text = "\n".join([
        SECTION, "",
        f"Measured {time.strftime('%Y-%m-%d')} with `python benchmarks/masking.py` (1 torch thread).", "",
        f"Training, the cartpole preset for {steps:,} env steps (stop rules off, best of {repeats}) on CartPole-v1 "
        "whose info carries an all-legal mask (a sync vector env of 8 copies): every masking path runs (reading, "
        "masked acting, storing the next mask, the masked target), the learning is the same.", "",
        "| env.action_mask | env steps / s | cost |", "|---|---|---|",
        f"| off | {train['off']:,.0f} | |",
        f"| auto | {train['auto']:,.0f} | {train['off'] / train['auto'] - 1:+.1%} time |", "",
        "A gradient step (batch 64, CartPole shapes, Double DQN, median of 5 x "
        f"{n:,}), with and without the next states' masks:", "",
        "| head | no mask (us) | mask (us) |", "|---|---|---|",
        *[f"| {h} ({'closed form' if h == 'shared' else 'autograd'}) | {learn[(h, False)]:.0f} | "
          f"{learn[(h, True)]:.0f} |" for h in ("shared", "dueling")], "",
        f"CrowdNav's room, 8 copies, 10 pedestrians, {cn_steps:,} vector steps of random (legal) actions:", "",
        "| mask_wall_turns | env steps / s |", "|---|---|",
        f"| false | {crowd[False]:,.0f} |", f"| true | {crowd[True]:,.0f} |", "",
    ])
    publish(SECTION, text)


if __name__ == "__main__":
    main()
