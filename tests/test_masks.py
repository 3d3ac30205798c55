"""Action masking: the masks read from an environment, acting and evaluating among legal actions only, the
target's max and argmax over legal next actions, the replays that keep the next state's mask, and a run on an
environment that refuses illegal actions (dqnlab_test_envs.MaskedChain)."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from dqnlab.agent.dqn import DQNAgent
from dqnlab.agent.masking import masked_argmax, random_legal
from dqnlab.agent.targets import td_target
from dqnlab.config import AgentConfig, EnvConfig, NetConfig, load_config
from dqnlab.envs.masks import MaskError, MaskReader, probe
from dqnlab.replay import Batch, PrioritizedReplay, UniformReplay
from dqnlab.replay.nstep import NStepFolder
from dqnlab.training.evaluate import Evaluator
from dqnlab.training.log import read_csv
from dqnlab.training.parts import assemble
from dqnlab.training.run import resume, run
from dqnlab_test_envs import MASKED, MaskedChain

# ---------------------------------------------------------------- the target, by hand


def test_target_ignores_illegal_next_actions_3_actions_by_hand():
    # Q_target(s', .) = (1, 5, 3); action 1 illegal in s'. r = 0.5, gamma = 0.9.
    r, g = torch.tensor([0.5]), torch.tensor([0.9])
    term = torch.tensor([False])
    q_t = torch.tensor([[1.0, 5.0, 3.0]])
    mask = torch.tensor([[True, False, True]])
    # DQN: max over all is 5 -> 0.5 + 0.9 * 5 = 5.0; over legal ones 3 -> 0.5 + 0.9 * 3 = 3.2
    assert td_target(r, g, term, q_t).item() == pytest.approx(5.0)
    assert td_target(r, g, term, q_t, next_mask=mask).item() == pytest.approx(3.2)
    # Double DQN: the online net Q(s', .) = (2, 9, 1) picks; unmasked it picks action 1 (rated 5 -> 5.0), masked
    # action 0 (the best legal one, rated 1 by the target net -> 0.5 + 0.9 * 1 = 1.4)
    q_o = torch.tensor([[2.0, 9.0, 1.0]])
    assert td_target(r, g, term, q_t, q_o).item() == pytest.approx(5.0)
    assert td_target(r, g, term, q_t, q_o, mask).item() == pytest.approx(1.4)
    # a terminal next state: no bootstrap, whatever its mask (none legal included)
    assert td_target(r, g, torch.tensor([True]), q_t, q_o, torch.zeros(1, 3, dtype=torch.bool)).item() == 0.5
    # an all-legal mask changes nothing
    assert td_target(r, g, term, q_t, q_o, torch.ones(1, 3, dtype=torch.bool)).item() == pytest.approx(5.0)


def test_target_mask_with_a_member_axis():
    q_t = torch.tensor([[[1.0, 5.0, 3.0]], [[4.0, 0.0, 2.0]]])  # (K=2, B=1, A=3)
    mask = torch.tensor([[[True, False, True]], [[False, True, True]]])
    y = td_target(torch.zeros(2, 1), torch.ones(2, 1), torch.zeros(2, 1, dtype=torch.bool), q_t, next_mask=mask)
    assert y.tolist() == [[3.0], [2.0]]


# ---------------------------------------------------------------- acting among legal actions


def test_random_legal_is_uniform_over_legal_actions():
    rng = np.random.default_rng(0)
    mask = np.array([[True, False, True, False, True]] * 30000)
    picks = random_legal(mask, rng.random(len(mask)))
    counts = np.bincount(picks, minlength=5) / len(picks)
    np.testing.assert_allclose(counts, [1 / 3, 0, 1 / 3, 0, 1 / 3], atol=0.01)
    assert masked_argmax(np.array([[1.0, 9.0, 2.0]]), np.array([[True, False, True]])).tolist() == [2]


def test_agent_never_picks_an_illegal_action():
    agent = DQNAgent(AgentConfig(), NetConfig(hidden=[16]), (4,), 3)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(500, 4)).astype(np.float32)
    mask = rng.random((500, 3)) < 0.5
    mask[np.arange(500), rng.integers(0, 3, 500)] = True  # at least one legal action in every row
    greedy = agent.q_values(obs).argmax(axis=1)
    assert not mask[np.arange(500), greedy].all(), "the unmasked greedy actions must hit some illegal ones"
    for eps in (0.0, 0.5, 1.0):
        actions = agent.act(obs, eps, rng, mask)
        assert mask[np.arange(500), actions].all()
        actions, q = agent.act_with_values(obs, eps, rng, mask)
        assert mask[np.arange(500), actions].all()
        np.testing.assert_allclose(q, agent.q_values(obs)[np.arange(500), actions])
    np.testing.assert_array_equal(agent.greedy(obs, mask), np.where(mask, agent.q_values(obs), -np.inf).argmax(1))


def test_unmasked_acting_draws_as_before():
    """Without a mask acting draws rng.random then rng.integers, as it always did (a run's draws unchanged)."""
    agent = DQNAgent(AgentConfig(), NetConfig(hidden=[8]), (4,), 3)
    obs = np.zeros((6, 4), dtype=np.float32)
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    actions = agent.act(obs, 1.0, a)
    b.random(6)
    np.testing.assert_array_equal(actions, b.integers(0, 3, size=6))
    assert a.bit_generator.state == b.bit_generator.state


# ---------------------------------------------------------------- reading masks


@pytest.mark.parametrize("via, source", [("info", "info"), ("method", "call")])
def test_probe_and_reader_on_a_sync_vector_env(via, source):
    cfg = EnvConfig(id=MASKED, kwargs={"via": via}, num_envs=3)
    from dqnlab.envs import make_vec_env

    envs = make_vec_env(cfg)
    try:
        assert probe(cfg, envs) == source
        assert probe(cfg.model_copy(update={"action_mask": "off"}), envs) is None
        reader = MaskReader(envs, source, 3)
        obs, infos = envs.reset(seed=0)
        np.testing.assert_array_equal(reader.read(infos), [MaskedChain.mask_of(0)] * 3)
        obs, _, term, _, infos = envs.step(np.array([0, 2, 0]))  # cell 0: 0 forward, 2 back
        cells = obs.argmax(axis=1)
        assert cells.tolist() == [1, 0, 1]
        np.testing.assert_array_equal(reader.read(infos, term), [MaskedChain.mask_of(c) for c in cells])
    finally:
        envs.close()


def test_probe_finds_no_masks_on_cartpole():
    cfg = EnvConfig(id="CartPole-v1", num_envs=2)
    from dqnlab.envs import make_vec_env

    envs = make_vec_env(cfg)
    assert probe(cfg, envs) is None
    envs.close()


@pytest.mark.parametrize("via, source", [("info", "info"), ("method", "call"), (None, None)])
def test_a_run_learns_spaces_and_mask_source_from_the_one_env_it_checks(via, source, tmp_path, monkeypatch):
    """inspect_env answers for the copy it makes, as probe would by making another: a run's start makes one
    single env besides its vector env (env.action_mask off: none asked)."""
    from dqnlab import envs as envs_mod
    from dqnlab.envs import inspect_env
    from dqnlab.training import parts as parts_mod

    cfg = EnvConfig(id=MASKED, kwargs={"via": via} if via else {}, num_envs=2) if via else EnvConfig(
        id="CartPole-v1", num_envs=2)
    from dqnlab.envs.masks import single_source

    space, n, single = inspect_env(cfg, single_source)
    assert single == source and n == (3 if via else 2)
    assert inspect_env(cfg)[2] is None  # nothing asked
    made = []
    real = envs_mod.make_env
    monkeypatch.setattr(envs_mod, "make_env", lambda *a, **k: made.append(a) or real(*a, **k))
    run_cfg = load_config("cartpole", ["train.total_steps=50"]).model_copy(update={"env": cfg})
    parts = parts_mod.assemble(run_cfg, tmp_path, progress=False)
    assert len(made) == 1
    assert (parts.collector.masks is None) == (source is None)
    parts.envs.close()


class _FakeVec:
    num_envs = 2


def test_reader_errors_and_terminal_states():
    reader = MaskReader(_FakeVec(), "info", 3)
    none = np.zeros((2, 3), dtype=bool)
    with pytest.raises(MaskError, match="allows no action in a state that is not terminal \\(copy 0\\)"):
        reader.read({"action_mask": none})
    with pytest.raises(MaskError, match="copy 1"):
        reader.read({"action_mask": none}, terminated=np.array([True, False]))
    # a terminal state may allow nothing: made all-legal (its target does not bootstrap)
    got = reader.read({"action_mask": none}, terminated=np.array([True, True]))
    assert got.all()
    with pytest.raises(MaskError, match="shape \\(2, 4\\)"):
        reader.read({"action_mask": np.ones((2, 4))})
    with pytest.raises(MaskError, match="at its first reset but not now"):
        reader.read({})
    # a copy whose info has no mask (the vector env's _action_mask flag False) allows every action
    got = reader.read({"action_mask": np.array([[1, 0, 1], [0, 0, 0]]), "_action_mask": np.array([True, False])})
    np.testing.assert_array_equal(got, [[True, False, True], [True, True, True]])


# ---------------------------------------------------------------- storing the next state's mask


@pytest.mark.parametrize("kind", [UniformReplay, PrioritizedReplay])
def test_replays_keep_the_next_mask_only_when_asked(kind):
    plain = kind(10, (2,), np.float32, 0.9)
    assert "next_mask" not in plain._fields
    masked = kind(10, (2,), np.float32, 0.9, mask_actions=3)
    obs = np.zeros((4, 2), dtype=np.float32)
    m = np.array([[1, 0, 1], [0, 1, 1], [1, 1, 0], [1, 0, 0]], dtype=bool)
    masked.add(obs, np.zeros(4, np.int64), np.arange(4, dtype=np.float32), obs, np.zeros(4, bool),
               np.zeros(4, bool), next_mask=m)
    b = masked.sample(16, np.random.default_rng(0))
    np.testing.assert_array_equal(b.next_mask, m[b.reward.astype(int)])
    plain.add(obs, np.zeros(4, np.int64), np.zeros(4, np.float32), obs, np.zeros(4, bool), np.zeros(4, bool))
    assert plain.sample(4, np.random.default_rng(0)).next_mask is None
    assert "next_mask" not in plain.state_arrays()
    with pytest.raises(ValueError, match="no action masks"):
        plain.add(obs, np.zeros(4, np.int64), np.zeros(4, np.float32), obs, np.zeros(4, bool), np.zeros(4, bool),
                  next_mask=m)
    # the checkpoint round trip, and a replay saved without masks loads as all legal
    again = kind(10, (2,), np.float32, 0.9, mask_actions=3)
    again.load_state_arrays(masked.state_arrays())
    np.testing.assert_array_equal(again.next_mask[:4], m)
    old = kind(10, (2,), np.float32, 0.9, mask_actions=3)
    old.load_state_arrays(plain.state_arrays())
    assert old.next_mask[:4].all() and len(old) == 4


def test_nstep_keeps_the_mask_of_the_state_it_bootstraps_from():
    folder = NStepFolder(2, 2, 0.5)
    obs = np.zeros((2, 1), dtype=np.float32)
    valid, no = np.ones(2, bool), np.zeros(2, bool)
    m1 = np.array([[1, 0, 1], [1, 1, 0]], dtype=bool)
    m2 = np.array([[0, 1, 1], [1, 0, 0]], dtype=bool)
    assert folder.push(obs, np.zeros(2), np.ones(2), obs + 1, no, no, valid, m1) is None
    out = folder.push(obs + 1, np.zeros(2), np.ones(2), obs + 2, np.array([False, True]), no, valid, m2)
    # copy 0's window closes at n = 2 (one transition), copy 1 terminates (two): all bootstrap from step 2's state
    assert len(out["action"]) == 3
    np.testing.assert_array_equal(out["next_mask"], [m2[0], m2[1], m2[1]])
    assert "next_mask" not in (folder.push(obs, np.zeros(2), np.ones(2), obs, valid, no, valid) or {})


# ---------------------------------------------------------------- runs on an env that refuses illegal actions

BASE = ["net.hidden=[32]", "env.num_envs=4", "agent.gamma=0.9", "agent.target_update_interval=50",
        "train.total_steps=1200", "train.learning_starts=200", "train.train_freq=4", "train.gradient_steps=1",
        "train.eval_every=400", "train.eval_episodes=4", "train.stop_threshold=null",
        "train.stop_after_evals=null", "train.checkpoint_every_episodes=40", "replay.capacity=5000",
        "explore.steps=800", "explore.end=0.1", "explore.eval_epsilon=0.2"]


def _cfg(*extra):
    return load_config("cartpole", [f"env.id={MASKED}", *BASE, *extra])


@pytest.mark.parametrize("extra", [
    [],
    ["env.kwargs={via: method}", "net.head=dueling"],  # action_masks() via VectorEnv.call; the autograd path
    ["agent.target=nstep", "agent.n_step=3", "replay.kind=prioritized", "train.record_values=true"],
    # Rainbow's parts: C51 on a noisy dueling head, n-step, prioritized (a* among legal actions by the mean)
    ["agent.distributional=c51", "agent.loss=huber", "net.noisy=true", "net.head=dueling", "agent.target=nstep",
     "replay.kind=prioritized"],
    ["agent.distributional=iqn", "agent.loss=huber", "agent.iqn_taus=8", "agent.iqn_target_taus=8",
     "agent.iqn_act_taus=8"],
])
def test_a_masked_run_never_takes_an_illegal_action(tmp_path, extra):
    """MaskedChain raises on an illegal action: the run (training, its evaluations with eval_epsilon 0.2, and the
    end) finishes only if no illegal action was ever taken; the replay's next masks are those of next_obs."""
    cfg = _cfg(*extra)
    result = run(cfg, tmp_path / "r", progress=False)
    assert result.summary["status"] == "finished", result.summary
    assert len(read_csv(tmp_path / "r" / "evals.csv")) >= 3
    (tmp_path / "probe").mkdir()
    parts = assemble(cfg, tmp_path / "probe", progress=False)
    assert parts.replay.mask_actions == 3 and parts.evaluator.masks is not None
    parts.envs.close()
    parts.evaluator.close()


def test_a_stored_next_mask_is_that_of_next_obs(tmp_path):
    cfg = _cfg("train.total_steps=300", "train.save_replay=true")
    run(cfg, tmp_path / "r", progress=False)
    latest = json.loads((tmp_path / "r" / "checkpoints" / "latest.json").read_text())["checkpoint"]
    with np.load(tmp_path / "r" / "checkpoints" / latest / "replay.npz", allow_pickle=False) as z:
        cells, masks, term = z["next_obs"].argmax(axis=1), z["next_mask"], z["terminated"]
    assert len(cells) >= 290
    live = ~term
    np.testing.assert_array_equal(masks[live], np.stack([MaskedChain.mask_of(c) for c in cells[live]]))


def test_without_masks_the_same_env_refuses_the_run(tmp_path):
    """The check above can fail: with env.action_mask=off the agent's random actions hit illegal ones."""
    from dqnlab.errors import RunStopped

    with pytest.raises(RunStopped, match="illegal"):
        run(_cfg("env.action_mask=off"), tmp_path / "r", progress=False)


def test_a_masked_run_pauses_and_resumes(tmp_path):
    cfg = _cfg("train.save_replay=true")
    first = run(cfg, tmp_path / "r", progress=False, pause_at=600)
    assert first.summary["status"] == "interrupted"
    second = resume(tmp_path / "r", progress=False)
    assert second.summary["status"] == "finished" and second.summary["env_steps"] >= 1200


def test_masked_population_trains(tmp_path):
    """Two seeds in one population on MaskedChain: both finish without an illegal action (stacked acting, the
    shared replays' next masks, the batched evaluation)."""
    from dqnlab.population.run import train_population

    cfgs = [_cfg(f"seed={s}", "train.total_steps=600") for s in (0, 1)]
    train_population(cfgs, tmp_path / "pop", progress=False)
    for s in (0, 1):
        summary = json.loads((tmp_path / "pop" / f"seed_{s}" / "summary.json").read_text())
        assert summary["status"] == "finished", summary


@pytest.mark.parametrize("head", ["shared", "dueling"])  # the closed-form and the vmap + autograd paths
def test_the_stacked_learners_masked_target_is_each_members(head):
    from dqnlab.population.stacked import PopulationAgent

    net = NetConfig(hidden=[16], head=head)
    singles = [DQNAgent(AgentConfig(lr=1e-2), net, (4,), 3) for _ in range(2)]
    twins = [DQNAgent(AgentConfig(lr=1e-2), net, (4,), 3) for _ in range(2)]
    for a, b in zip(singles, twins, strict=True):
        b.online.load_state_dict(a.online.state_dict())
        b.target.load_state_dict(a.target.state_dict())
    pop = PopulationAgent(twins)
    rng = np.random.default_rng(0)
    K, B = 2, 8
    mask = rng.random((K, B, 3)) < 0.5
    mask[..., 0] = True
    batch = Batch(obs=rng.normal(size=(K, B, 4)).astype(np.float32), action=rng.integers(0, 3, (K, B)),
                  reward=rng.normal(size=(K, B)).astype(np.float32), discount=np.full((K, B), 0.9, np.float32),
                  terminated=np.zeros((K, B), bool), next_obs=rng.normal(size=(K, B, 4)).astype(np.float32),
                  weights=np.ones((K, B), np.float32), indices=np.zeros((K, B), np.int64), next_mask=mask)
    td = pop.learn(batch).td_error
    for k, agent in enumerate(singles):
        mine = Batch(**{f: None if (v := getattr(batch, f)) is None else v[k] for f in batch.__dataclass_fields__})
        info = agent.learn(mine)
        torch.testing.assert_close(td[k], info.td_error, atol=1e-6, rtol=1e-5)
    unmasked = Batch(**{**{f: getattr(batch, f) for f in batch.__dataclass_fields__}, "next_mask": None})
    assert not torch.allclose(PopulationAgent(twins).learn(unmasked).td_error, td), "the masks must matter here"


def test_an_env_whose_state_allows_nothing_stops_the_run_naming_the_step(tmp_path):
    class NoLegal(gym.Wrapper):
        def step(self, action):
            obs, r, term, trunc, info = self.env.step(action)
            return obs, r, term, trunc, {**info, "action_mask": np.zeros(3, dtype=bool)}

    if "dqnlab-test/NoLegal-v0" not in gym.registry:
        gym.register("dqnlab-test/NoLegal-v0", entry_point=lambda: NoLegal(MaskedChain(illegal="catastrophe")),
                     max_episode_steps=30)
    from dqnlab.errors import RunStopped

    with pytest.raises(RunStopped, match="at env step 0: MaskError: .*allows no action"):
        run(load_config("cartpole", ["env.id=dqnlab-test/NoLegal-v0", *BASE]), tmp_path / "r", progress=False)


# ---------------------------------------------------------------- evaluation


def test_evaluator_passes_masks_and_draws_random_actions_among_legal_ones():
    evaluator = Evaluator(EnvConfig(id=MASKED), episodes=3)
    seen = []

    def act(obs, mask):
        seen.append(mask.copy())
        return np.where(mask, np.zeros_like(mask, dtype=float), -1.0).argmax(axis=1)  # the first legal action

    result = evaluator.run(act, seed=0, epsilon=0.5, n_actions=3)  # MaskedChain raises on an illegal one
    evaluator.close()
    assert len(result.returns) == 3 and seen and all(m.shape == (3, 3) for m in seen)


# ---------------------------------------------------------------- learning: masking matters


@pytest.mark.slow
def test_masking_lets_dqn_reach_the_goal_far_more_often(tmp_path):
    """MaskedChain (7 cells) with catastrophic illegal actions (reward -1, the episode ends), 2,000 env steps. The
    masked agent ends greedy-perfect, and most of its training episodes reach the goal; the unmasked one, whose
    random actions die a third of the time, reaches it far less often (over seeds 0-7: masked 139-178 goals in
    155-191 episodes, all final evaluations 1.0; unmasked 0-61 goals in 305-374 episodes, half never solved)."""
    extra = ["env.kwargs={illegal: catastrophe, length: 7}", "train.total_steps=2000", "explore.steps=1500",
             "explore.eval_epsilon=0.0", "train.eval_every=1000", "train.eval_episodes=4"]
    goals = {}
    for mode in ("auto", "off"):
        summary = run(_cfg(*extra, f"env.action_mask={mode}"), tmp_path / mode, progress=False).summary
        rows = read_csv(tmp_path / mode / "metrics.csv")
        goals[mode] = sum(float(r["return"]) > 0 for r in rows)
        if mode == "auto":
            assert summary["final_eval_mean"] == pytest.approx(1.0), summary
            assert goals[mode] > len(rows) / 2
    assert goals["auto"] > 2 * goals["off"], goals


def test_record_keeps_to_legal_actions(tmp_path):
    """dqnlab record of a masked MaskedChain run (which raises on an illegal action), half its actions random."""
    from dqnlab.envs.masks import single_mask
    from dqnlab.record import record_run

    run(_cfg("train.total_steps=300"), tmp_path / "r", progress=False)
    rec = record_run(tmp_path / "r", episodes=3, epsilon=0.5, out=tmp_path / "r" / "rec.gif")
    assert len(rec.returns) == 3 and rec.frames > 3
    assert single_mask(gym.make(MASKED), {"action_mask": np.zeros(3, bool)}).all()  # terminal: none legal
    env = gym.make(MASKED, via="method")
    env.reset()
    np.testing.assert_array_equal(single_mask(env, {}), MaskedChain.mask_of(0))
    assert single_mask(gym.make("CartPole-v1"), {}) is None
