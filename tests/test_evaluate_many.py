"""evaluate_many: M members' evaluations stepped together, one act call per step for all of them, each result the
same as that member's own Evaluator.run."""

from __future__ import annotations

import numpy as np
import pytest

from dqnlab.config import EnvConfig
from dqnlab.envs.crowdnav import ENV_ID as CROWDNAV
from dqnlab.training.evaluate import Evaluator, evaluate_many

EPSILONS = [0.0, 0.1, 0.3]


def linear_policies(obs_size: int, n_actions: int, members: int, seed: int = 7) -> list:
    """Fixed deterministic policies, different per member: the argmax of a random linear map of the obs."""
    weights = np.random.default_rng(seed).normal(size=(members, obs_size, n_actions))
    return [lambda obs, w=w: np.argmax(obs.reshape(len(obs), -1) @ w, axis=1) for w in weights]


class Stacked:
    """The population's act: obs[M, copies, ...] -> actions[M, copies], member m by its own policy; records the
    shapes it was called with."""

    def __init__(self, policies):
        self.policies, self.shapes = policies, []

    def __call__(self, obs):
        self.shapes.append(obs.shape)
        return np.stack([p(o) for p, o in zip(self.policies, obs, strict=True)])


def count_steps(evaluator: Evaluator) -> list[int]:
    """Wrap the evaluator's env so its vector steps are counted, round by round (one element per reset)."""
    rounds, step, reset = [], evaluator.envs.step, evaluator.envs.reset

    def counted_reset(**kwargs):
        rounds.append(0)
        return reset(**kwargs)

    def counted_step(actions):
        rounds[-1] += 1
        return step(actions)

    evaluator.envs.reset, evaluator.envs.step = counted_reset, counted_step
    return rounds


def make(env: EnvConfig, episodes: int, members: int) -> list[Evaluator]:
    return [Evaluator(env, episodes) for _ in range(members)]


def close(evaluators) -> None:
    for e in evaluators:
        e.close()


def same(a, b) -> None:
    assert (a.returns, a.lengths, a.scores, a.seed, a.infos) == (b.returns, b.lengths, b.scores, b.seed, b.infos)


@pytest.mark.parametrize("episodes", [5, 20])  # one round; two rounds over 16 copies (the second keeps 4)
def test_each_member_equals_its_own_run(episodes):
    env = EnvConfig(id="CartPole-v1")
    seeds = [11, 12, 13]
    policies = linear_policies(4, 2, 3)
    singles, many = make(env, episodes, 3), make(env, episodes, 3)
    try:
        single_steps = [count_steps(e) for e in singles]
        many_steps = [count_steps(e) for e in many]
        expected = [e.run(p, s, eps, 2) for e, p, s, eps in zip(singles, policies, seeds, EPSILONS, strict=True)]
        act = Stacked(policies)
        results = evaluate_many(many, act, seeds, EPSILONS, 2)
    finally:
        close(singles + many)
    assert len(results) == 3
    for got, want in zip(results, expected, strict=True):
        same(got, want)
        assert len(got.returns) == episodes
    assert len({tuple(r.lengths) for r in results}) == 3  # the members really differ
    assert len(set(expected[0].lengths)) > 1  # and their episodes vary in length
    copies = min(episodes, 16)
    assert set(act.shapes) == {(3, copies, 4)}
    # each env stepped only while its round ran, as alone; one act call per step while any member's round ran
    assert many_steps == single_steps and len(single_steps[0]) == -(-episodes // copies)
    assert len({sum(c) for c in single_steps}) > 1
    assert len(act.shapes) == sum(max(member) for member in zip(*single_steps, strict=True))


def test_infos_match_on_crowdnav():
    env = EnvConfig(id=CROWDNAV)
    singles, many = make(env, 4, 3), make(env, 4, 3)
    try:
        space = singles[0].envs.single_observation_space
        n_actions = int(singles[0].envs.single_action_space.n)
        policies = linear_policies(int(np.prod(space.shape)), n_actions, 3, seed=1)
        seeds = [0, 1, 2]
        expected = [e.run(p, s, eps, n_actions)
                    for e, p, s, eps in zip(singles, policies, seeds, EPSILONS, strict=True)]
        act = Stacked(policies)
        results = evaluate_many(many, act, seeds, EPSILONS, n_actions)
    finally:
        close(singles + many)
    for got, want in zip(results, expected, strict=True):
        assert {"success", "collision", "timeout", "path_length"} <= set(want.infos)
        same(got, want)
    assert set(act.shapes) == {(3, 4, *space.shape)}


def test_mismatched_inputs_raise():
    cart = EnvConfig(id="CartPole-v1")
    act = Stacked(linear_policies(4, 2, 2))
    cases = [
        ((cart, 10), (cart, 20), "copies=16, episodes=20"),  # copies differ
        ((cart, 20), (cart, 17), "episodes=17"),  # same copies, episodes differ
        ((cart, 4), (EnvConfig(id=CROWDNAV), 4), "observation shape"),
    ]
    for (env_a, ep_a), (env_b, ep_b), words in cases:
        evaluators = [Evaluator(env_a, ep_a), Evaluator(env_b, ep_b)]
        try:
            with pytest.raises(ValueError, match=rf"evaluators\[1\] has .*{words}"):
                evaluate_many(evaluators, act, [0, 1], [0.0, 0.0], 2)
        finally:
            close(evaluators)
    evaluators = make(cart, 4, 2)
    try:
        with pytest.raises(ValueError, match="2 evaluators but 1 seeds and 2 epsilons"):
            evaluate_many(evaluators, act, [0], [0.0, 0.0], 2)
        with pytest.raises(ValueError, match=r"shape \(4,\).*\(2, 4\)"):
            evaluate_many(evaluators, lambda obs: np.zeros(4, dtype=int), [0, 1], [0.0, 0.0], 2)
    finally:
        close(evaluators)
    assert evaluate_many([], act, [], [], 2) == []


def test_after_step_sees_each_episode_end_once_before_its_reset():
    """Evaluator.run's after_step: every counted episode's end is seen exactly once, at the step that ended it, with
    the env's state of that end (CrowdNav's world still holds the collision); 20 episodes on 16 copies make a last
    round whose surplus copies carry indices >= 20; the result is the run without the hook."""
    env = EnvConfig(id=CROWDNAV, num_envs=4)
    policy = linear_policies(105, 21, 1)[0]
    ends, collisions, seen = [], [], set()

    def hook(envs, index, stepped):
        world = envs.unwrapped.world
        ends.extend(index[stepped & (world.collision | world.success | world.timeout)].tolist())
        collisions.extend(index[stepped & world.collision].tolist())
        seen.update(index.tolist())

    hooked, plain = Evaluator(env, 20), Evaluator(env, 20)
    try:
        result = hooked.run(policy, seed=3, after_step=hook)
        base = plain.run(policy, seed=3)
    finally:
        hooked.close()
        plain.close()
    assert result.returns == base.returns
    assert seen == set(range(32))  # two rounds of 16
    assert sorted(i for i in ends if i < 20) == list(range(20))
    assert sorted(i for i in collisions if i < 20) == [i for i in range(20) if result.infos["collision"][i]]
