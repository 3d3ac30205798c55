"""Which runs can share a population, and the seeds a user asks for.

Members of one population step their environments and take their gradient steps together, so what fixes the
shapes of the stacked arrays, and the shared clock that says when to learn and when to evaluate, must be the same
for all of them (``SHARED``). Everything else may differ: the seed, the learning rate, gamma, the loss, Double DQN,
the target network's updates, the exploration schedule, n-step targets, the stop rules, the budget.
"""

from __future__ import annotations

import json
import re
from typing import Any

from dqnlab.config import ConfigError, RunConfig

# The fields every member of a population shares (dotted paths into the config; a section means all of it).
SHARED = (
    "env", "net", "replay.capacity", "replay.batch_size", "replay.frames", "agent.optimizer",
    "train.learning_starts", "train.train_freq", "train.gradient_steps", "train.eval_every", "train.eval_episodes",
    "train.device", "train.torch_threads", "train.save_replay", "train.record_values",
)


def _at(data: dict[str, Any], dotted: str) -> Any:
    for key in dotted.split("."):
        data = data.get(key) if isinstance(data, dict) else None
    return data


# Config choices the stacked learner does not implement, as (dotted field, the value that means "off"): a member
# with another value trains alone (``train --seeds`` says so before anything runs; a grid runs it as its own task).
UNSTACKED: tuple[tuple[str, Any], ...] = (
    ("net.noisy", False),
    ("agent.distributional", "none"),
    ("agent.demo_margin", 0.0),
    ("train.update", "steps"),  # the population's clock owes gradient steps; it has no fit at episode ends
)


def unstacked(cfg: RunConfig) -> str | None:
    """The first field that keeps ``cfg`` out of a population, as ``field = value``, or None."""
    data = cfg.model_dump(mode="json")
    for field, off in UNSTACKED:
        value = _at(data, field)
        if value != off:
            return f"{field} = {value!r}"
    return None


def slower_stacked(cfg: RunConfig) -> str | None:
    """Why ``cfg``'s members would learn slower stacked than one after another, or None: a convolutional network
    (net.family cnn or conv1d) on the CPU, where ``torch.vmap`` over the members' convolutions costs 1.3-2.5x a
    member's own gradient step per member (benchmarks/stacked_learn.py --conv); an MLP's members learn faster
    stacked (a K = 4 population of ``cartpole`` 2.85x the env steps per second of one run). ``compare --fuse
    auto`` and ``tune`` then train such members apart; ``train --seeds`` still stacks them, as asked."""
    if cfg.net.family == "mlp":
        return None
    device = cfg.train.device
    if device == "cuda" or (device == "auto" and _cuda()):
        return None
    return f"net.family = {cfg.net.family!r} on the CPU"


def _cuda() -> bool:
    import torch

    return torch.cuda.is_available()


def fuse_key(cfg: RunConfig) -> str:
    """A string equal for two configs exactly when they can train in one population."""
    data = cfg.model_dump(mode="json")
    return json.dumps({f: _at(data, f) for f in SHARED}, sort_keys=True, default=str)


def check_members(cfgs: list[RunConfig]) -> None:
    """ConfigError naming the first shared field in which a member differs from the first one."""
    if not cfgs:
        raise ConfigError("a population needs at least one member")
    for k, cfg in enumerate(cfgs):
        why = unstacked(cfg)
        if why is not None:
            raise ConfigError(f"population member {k} ({cfg.name}, seed {cfg.seed}) has {why}, which populations do "
                              f"not train yet; train each seed apart (dqnlab train ... --seed N)")
    first = cfgs[0].model_dump(mode="json")
    for k, cfg in enumerate(cfgs[1:], start=1):
        data = cfg.model_dump(mode="json")
        for f in SHARED:
            if _at(data, f) != _at(first, f):
                raise ConfigError(
                    f"population member {k} ({cfg.name}, seed {cfg.seed}) has {f} = {_at(data, f)!r} but member 0 "
                    f"has {_at(first, f)!r}: members must share {', '.join(SHARED)}; train it apart")


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: "0-9", "0,3,7", "0-4,10" or one seed; each seed once, in the order given."""
    seeds: list[int] = []
    for part in str(text).replace(" ", "").split(","):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ConfigError(f"--seeds = {text!r}: allowed are seeds and ranges such as 0-9, 0,3,7 or 0-4,10 "
                              "(non-negative integers)")
        low, high = int(m.group(1)), int(m.group(2) if m.group(2) is not None else m.group(1))
        if high < low:
            raise ConfigError(f"--seeds = {text!r}: the range {part} runs backwards (write {high}-{low})")
        for s in range(low, high + 1):
            if s in seeds:
                raise ConfigError(f"--seeds = {text!r}: seed {s} is named twice")
            seeds.append(s)
    if len(seeds) > 4096:
        raise ConfigError(f"--seeds = {text!r}: {len(seeds)} seeds; at most 4096 in one population")
    return seeds


def with_seeds(cfg: RunConfig, seeds: list[int]) -> list[RunConfig]:
    return [cfg.model_copy(update={"seed": s}) for s in seeds]
