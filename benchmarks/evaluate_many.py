"""Evaluating M members at once (evaluate_many, one stacked network pass per step for all M) against M
sequential Evaluator.run calls, on CartPole-v1 with a 4-64-64-2 MLP per member, 10 episodes each. Two kinds of
policy: the MLPs as initialised (episodes of a few dozen steps) and MLPs that balance (a linear controller found
by a seeded random search, written into the MLP's weights: episodes of up to 500 steps, as a trained member
plays). Prints the medians of ``--repeats`` timings, taken in turn (sequential, many, sequential, many...).

    .venv/bin/python benchmarks/evaluate_many.py --members 1 4 10 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from dqnlab.config import EnvConfig
from dqnlab.nets.mlp import MLPQNet
from dqnlab.training.evaluate import Evaluator, evaluate_many

ENV = EnvConfig(id="CartPole-v1")
EPISODES = 10


def balancing_weights(count: int, seed: int = 0) -> list[np.ndarray]:
    """``count`` linear controllers w (action 1 iff w . obs > 0) that keep the pole up for most of 500 steps."""
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    evaluator = Evaluator(ENV, EPISODES)
    try:
        while len(found) < count:
            w = rng.normal(size=4)
            result = evaluator.run(lambda obs, w=w: (obs @ w > 0).astype(np.int64), seed=len(found))
            if np.mean(result.lengths) >= 300:
                found.append(w)
    finally:
        evaluator.close()
    return found


def mlp(w: np.ndarray | None, seed: int) -> MLPQNet:
    """A 4-64-64-2 MLP: as initialised (``w`` None), or computing q = (relu(-w.obs), relu(w.obs)) so that its
    greedy action is the controller's."""
    torch.manual_seed(seed)
    net = MLPQNet(4, [64, 64], 2, "relu")
    if w is not None:
        with torch.no_grad():
            for layer in (*net.hidden, net.out):
                layer.weight.zero_()
                layer.bias.zero_()
            net.hidden[0].weight[0] = torch.as_tensor(w)
            net.hidden[0].weight[1] = -torch.as_tensor(w)
            net.hidden[1].weight[0, :2] = torch.tensor([1.0, -1.0])
            net.hidden[1].weight[1, :2] = torch.tensor([-1.0, 1.0])
            net.out.weight[0, 1] = 1.0
            net.out.weight[1, 0] = 1.0
    return net.eval()


def single_act(net: MLPQNet):
    @torch.inference_mode()
    def act(obs: np.ndarray) -> np.ndarray:
        return net(torch.as_tensor(obs)).numpy().argmax(axis=1)
    return act


def stacked_act(nets: list[MLPQNet]):
    """obs[M, copies, 4] -> actions[M, copies]: the M networks' layers stacked, one batched matmul per layer."""
    def stack(layer: str | int) -> tuple[torch.Tensor, torch.Tensor]:
        mods = [net.out if layer == "out" else net.hidden[layer] for net in nets]
        return torch.stack([m.weight.T for m in mods]), torch.stack([m.bias for m in mods])[:, None]

    layers, out = [stack(0), stack(1)], stack("out")

    @torch.inference_mode()
    def act(obs: np.ndarray) -> np.ndarray:
        x = torch.as_tensor(obs)
        for weight, bias in layers:
            x = torch.relu(torch.baddbmm(bias, x, weight))
        return torch.baddbmm(out[1], x, out[0]).numpy().argmax(axis=2)
    return act


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 4, 10])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    controllers = balancing_weights(max(args.members))
    print(f"CartPole-v1, {EPISODES} episodes per member, 4-64-64-2 MLPs, medians of {args.repeats}")
    print("policy       M  steps/member  sequential s  many s  speed-up  same results")
    for kind in ("initialised", "balancing"):
        for m in args.members:
            nets = [mlp(controllers[i] if kind == "balancing" else None, seed=i) for i in range(m)]
            seeds, epsilons = [100 + i for i in range(m)], [0.0] * m
            singles, many = [Evaluator(ENV, EPISODES) for _ in range(m)], [Evaluator(ENV, EPISODES) for _ in range(m)]
            seq_t, many_t = [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                expected = [e.run(single_act(net), s, eps, 2)
                            for e, net, s, eps in zip(singles, nets, seeds, epsilons, strict=True)]
                seq_t.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                got = evaluate_many(many, stacked_act(nets), seeds, epsilons, 2)
                many_t.append(time.perf_counter() - t0)
            for e in singles + many:
                e.close()
            same = all((a.returns, a.lengths) == (b.returns, b.lengths) for a, b in zip(got, expected, strict=True))
            steps = np.mean([np.mean(r.lengths) for r in expected])
            seq, mny = statistics.median(seq_t), statistics.median(many_t)
            print(f"{kind:11s} {m:2d}  {steps:12.0f}  {seq:12.3f}  {mny:6.3f}  {seq / mny:7.2f}x  {same}")


if __name__ == "__main__":
    main()
