"""Learning from demonstrations: ``replay.demonstrations`` episodes of a reference planner of the environment
(``replay.demonstrator``; ``dqnlab.envs.demos``) stored in a new run's replay before its first step, as the
run's own transitions would be: the same reward transform, n-step folding and action masks. They are not the
run's env steps (``env_steps`` counts the agent's alone, so ``train.learning_starts`` and the budget mean what
they meant) and, like any transition, leave the replay once ``replay.capacity`` newer ones have come. With
``agent.demo_margin`` the replay flags them, and the learner adds DQfD's large-margin loss on them (Hester et al.
2018: the demonstrator's action must beat every other by ``agent.demo_margin_l``).

The episodes are seeded apart from training's, its evaluations' and ``dqnlab eval``'s (``demo_seed``), and draw
nothing from the run's generators: a run with them is the run without them but for what its replay holds. What
was stored is written to ``demonstrations.json`` in the run folder (episodes, transitions, the planner's
success rate, mean return and length). A resume brings the demonstrations back with the replay it saved; one
without its replay (pixels, ``train.save_replay = false``) goes on without them.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from dqnlab.io import atomic_write_text
from dqnlab.replay.nstep import NStepFolder
from dqnlab.training.collect import Step, store
from dqnlab.training.rewards import make_transform

FILE = "demonstrations.json"


def demo_seed(run_seed: int) -> int:
    """The first demonstration episode's seed (episode j: + j), apart from the training seeds (run_seed + copy),
    the evaluation seeds (``evaluate.eval_seed``: 1,000,000 + 100,003 run_seed + 1,009 k) and ``dqnlab eval``'s."""
    return (500_000_000 + run_seed * 1_000_003) % (2**31 - 1)


def store_demonstrations(run: Any) -> dict[str, Any] | None:
    """Store the run's demonstrations in its replay (``run``: a ``training.parts.Parts`` not yet stepped) and
    write demonstrations.json; what it says, or None without ``replay.demonstrations`` or where the replay holds
    transitions already (stored before, or brought back by a checkpoint)."""
    cfg = run.cfg
    episodes = cfg.replay.demonstrations
    if not episodes or len(run.replay):
        return None
    from dqnlab.envs import demos

    a = cfg.agent
    transform = make_transform(cfg.env)  # its own: a transform's state (Atari's lives) is per copy
    masked = run.collector.masks is not None
    folder: NStepFolder | None = None
    stored, returns, lengths, success = 0, [], [], []
    ret: np.ndarray | None = None
    length: np.ndarray | None = None
    for st in demos.steps(cfg.env, cfg.replay.demonstrator, episodes, demo_seed(cfg.seed)):
        n = len(st["valid"])
        if ret is None:  # a batch's first step
            ret, length = np.zeros(n), np.zeros(n, dtype=np.int64)
            if a.target != "td" and (folder is None or len(folder.pending) != n):
                folder = NStepFolder(n, a.n_step if a.target == "nstep" else None, a.gamma)
        next_mask = None
        if masked:
            next_mask = st.get("next_mask", np.ones((n, run.n_actions), dtype=bool))
        step = Step(st["obs"], st["actions"], st["next_obs"], st["reward"], st["terminated"], st["truncated"],
                    st["infos"], st["valid"], None, next_mask)
        reward, terminated = transform(step)
        stored += store(run.replay, folder, step, np.asarray(reward, dtype=np.float32), terminated, demo=True)
        valid = st["valid"]
        ret[valid] += st["reward"][valid]
        length[valid] += 1
        ended = valid & (st["terminated"] | st["truncated"])
        for i in np.flatnonzero(ended):
            returns.append(float(ret[i]))
            lengths.append(int(length[i]))
            if "success" in st["infos"]:
                success.append(bool(st["infos"]["success"][i]))
        if not (valid & ~ended).any():
            ret = length = None
    out = {"demonstrator": cfg.replay.demonstrator, "episodes": len(returns), "transitions": stored,
           "first_seed": demo_seed(cfg.seed), "mean_return": float(np.mean(returns)),
           "mean_length": float(np.mean(lengths)),
           "success_rate": float(np.mean(success)) if success else None}
    atomic_write_text(run.run_dir / FILE, json.dumps(out, indent=2) + "\n")
    rate = "" if out["success_rate"] is None else f", success {out['success_rate']:.3f}"
    run.progress.message(f"stored {stored:,} transitions of {len(returns)} demonstration episodes "
                         f"({out['demonstrator']}{rate}, mean return {out['mean_return']:.2f}) in the replay")
    return out
