"""ORCA pedestrians (``pedestrian_model="orca"``) against ORCA's known cases, the half-planes and the linear
program checked directly, and CrowdNav's square crossing scenario."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.envs.crowdnav import orca
from dqnlab.envs.crowdnav.world import CrowdWorld, settings

ENV_ID = "dqnlab/CrowdNav-v0"
CONTACT = 2 * orca.RADIUS_M  # bodies of 0.3 m touch below 0.6 m between centres


def walk(starts, goals, seconds: float = 30.0, dt: float = 0.25):
    """ORCA agents from ``starts`` to ``goals`` (each stops within 0.3 m of its goal): (least distance between two
    centres, largest distance left to a goal, seconds taken)."""
    pos = np.array(starts, dtype=float)[None]
    goal = np.array(goals, dtype=float)[None]
    vel = np.zeros_like(pos)
    walking = np.ones(pos.shape[:2], dtype=bool)
    least = np.inf
    t = 0.0
    while walking.any() and t < seconds:
        orca.step(pos, vel, goal, walking, dt)
        t += dt
        d = np.linalg.norm(pos[0, :, None] - pos[0, None], axis=-1) + np.eye(pos.shape[1]) * 1e9
        least = min(least, d.min())
        assert np.linalg.norm(vel, axis=-1).max() <= orca.V_PREF_M_S + 1e-9
        walking &= np.linalg.norm(goal - pos, axis=-1) >= 0.3
    return least, np.linalg.norm(goal - pos, axis=-1).max(), t


def test_two_agents_head_on_pass_without_contact():
    # 5 cm off the common line: exactly on it, ORCA's symmetric solution only slows both down (RVO2's own
    # examples perturb their agents for this reason)
    least, left, t = walk([(-4.0, 0.0), (4.0, 0.05)], [(4.0, 0.0), (-4.0, 0.05)])
    assert least >= CONTACT and left < 0.3 and t < 12.0


def test_two_agents_crossing_pass_without_contact():
    least, left, t = walk([(-4.0, 0.0), (0.02, -4.0)], [(4.0, 0.0), (0.02, 4.0)])
    assert least >= CONTACT and left < 0.3 and t < 12.0


@pytest.mark.parametrize("seed", [2, 4, 7, 10, 15])
def test_a_crowd_of_five_on_the_circle_reaches_its_goals_without_contact(seed):
    rng = np.random.default_rng(seed)  # random angles on the 4 m circle, starts at least 0.8 m apart
    angles = rng.uniform(0, 2 * np.pi, 5)
    starts = 4.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert (np.linalg.norm(starts[:, None] - starts[None], axis=-1) + np.eye(5) * 9).min() >= 0.8
    least, left, t = walk(starts, -starts)
    assert least >= CONTACT and left < 0.3 and t < 30.0


def test_the_velocity_chosen_satisfies_every_half_plane():
    rng = np.random.default_rng(0)
    n, p = 40, 6
    pos = rng.uniform(-3, 3, (n, p, 2))
    vel = rng.uniform(-0.7, 0.7, (n, p, 2))
    pref = rng.uniform(-1, 1, (n, p, 2))
    new = orca.new_velocities(pos, vel, pref, 0.3, 1.0, 0.25)
    m = n * p
    rep = np.repeat(np.arange(n), p)
    not_self = np.broadcast_to(~np.eye(p, dtype=bool), (n, p, p)).reshape(m, p)
    point, direction, valid = orca.orca_lines(pos.reshape(m, 2), vel.reshape(m, 2), pos[rep], vel[rep],
                                              np.full((m, p), 0.3), not_self, 0.3, 0.25, orca.TIME_HORIZON_S,
                                              orca.NEIGHBOR_DIST_M, orca.MAX_NEIGHBORS)
    v = new.reshape(m, 2)
    _, failed = orca._lp2(point, direction, valid, 1.0, pref.reshape(m, 2), False)
    feasible = failed == valid.shape[1]
    assert feasible.sum() > m // 2  # most are feasible; the others went through the 3D program
    side = orca._det(direction, point - v[:, None, :])  # > 0: on the forbidden side
    assert (np.where(valid, side, -1.0)[feasible] <= 1e-9).all()
    assert (np.linalg.norm(v, axis=-1) <= 1.0 + 1e-9).all()
    # the 3D program minimises the largest violation: no worse than keeping the old velocity
    worst_new = np.where(valid, side, -np.inf).max(axis=1)
    worst_old = np.where(valid, orca._det(direction, point - vel.reshape(m, 1, 2)), -np.inf).max(axis=1)
    assert (worst_new[~feasible] <= np.maximum(worst_old[~feasible], 0.0) + 1e-9).all()


def test_alone_an_agent_takes_its_preferred_velocity_capped_at_its_speed():
    pos = np.array([[[0.0, 0.0], [20.0, 0.0]]])  # beyond the 10 m neighbour distance
    pref = np.array([[[0.6, 0.0], [3.0, 4.0]]])
    new = orca.new_velocities(pos, np.zeros_like(pos), pref, 0.3, 1.0, 0.25)
    np.testing.assert_allclose(new, [[[0.6, 0.0], [0.6, 0.8]]])


def test_orca_option_in_the_env_keeps_bodies_apart():
    for scenario in ("circle_crossing", "square_crossing"):
        venv = gym.make_vec(ENV_ID, num_envs=16, vectorization_mode="vector_entry_point", scenario=scenario,
                            pedestrian_model="orca")
        venv.reset(seed=3)
        rng = np.random.default_rng(0)
        world = venv.unwrapped.world
        least = np.inf
        for _ in range(100):
            venv.step(rng.integers(21, size=16))
            d = np.linalg.norm(world.ped[:, :, None] - world.ped[:, None], axis=-1) + np.eye(5) * 1e9
            least = min(least, d.min())
        assert least >= CONTACT, scenario  # social force lets them overlap (its bodies are points)
        assert np.abs(world.ped_v0 - orca.V_PREF_M_S).max() == 0.0


def test_orca_and_social_force_play_the_same_starts_and_orca_episodes_repeat():
    a = gym.make(ENV_ID, pedestrian_model="orca")
    b = gym.make(ENV_ID)
    a.reset(seed=5)
    b.reset(seed=5)
    np.testing.assert_array_equal(a.unwrapped.world.ped, b.unwrapped.world.ped)
    runs = []
    for _ in range(2):
        a.reset(seed=5)
        obs = []
        for _ in range(30):
            o, _, term, trunc, _ = a.step(10)
            obs.append(o)
            if term or trunc:
                break
        runs.append(obs)
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_orca_pedestrians_that_see_the_robot_avoid_it():
    def closest(visible: bool) -> float:
        env = gym.make(ENV_ID, pedestrian_model="orca", robot_visible=visible, num_pedestrians=1)
        world = env.unwrapped.world
        env.reset(seed=0)
        world.ped[0, 0], world.ped_goal[0, 0] = (0.05, 4.0), (0.05, -4.0)  # head on down the robot's line
        least = np.inf
        for _ in range(30):
            *_, term, trunc, info = env.step(10)
            least = min(least, float(np.linalg.norm(world.ped[0, 0] - world.robot[0])))
            if term or trunc:
                break
        return least

    assert closest(False) < CONTACT <= closest(True)


def test_pedestrian_model_and_scenario_are_checked():
    with pytest.raises(ValueError, match="pedestrian_model = 'rvo'.*'social_force', 'orca'"):
        settings(pedestrian_model="rvo")
    with pytest.raises(ValueError, match="pedestrian_model = 'orca' with scenario = 'room'"):
        gym.make(ENV_ID, scenario="room", pedestrian_model="orca")


# ---------------------------------------------------------------- square crossing

def test_square_crossing_starts_and_goals():
    s = settings(scenario="square_crossing", num_pedestrians=8)
    w = CrowdWorld(s, 1)
    for seed in range(20):
        w.reset_world(0, np.random.default_rng(seed))
        np.testing.assert_array_equal(w.robot[0], (0.0, -4.0))
        np.testing.assert_array_equal(w.goal[0], (0.0, 4.0))
        starts, goals = w.ped[0], w.ped_goal[0]
        assert (np.abs(starts) <= 5.0).all() and (np.abs(goals) <= 5.0).all()
        assert (starts[:, 0] * goals[:, 0] <= 0).all()  # opposite sides of the square
        every = np.concatenate([w.robot, w.goal, starts, goals])
        d = np.linalg.norm(every[:, None] - every[None], axis=-1) + np.eye(len(every)) * 1e9
        assert d.min() >= 0.8 - 1e-12


def test_square_crossing_passes_gymnasiums_checker_and_repeats():
    env = gym.make(ENV_ID, scenario="square_crossing").unwrapped
    check_env(env, skip_render_check=True)
    env.reset(seed=4)
    first = env.world.ped.copy()
    env.reset(seed=4)
    np.testing.assert_array_equal(env.world.ped, first)
    assert env.settings.max_steps == 100 and env.settings.num_pedestrians == 5


@pytest.mark.parametrize("options", [
    {"scenario": "square_crossing", "pedestrian_model": "orca"},
    {"pedestrian_model": "orca", "robot_visible": True, "kinematics": "holonomic"},
    {"scenario": "square_crossing", "robot_visible": True, "kinematics": "holonomic"},
])
def test_vector_env_equals_single_envs_with_the_new_options(options):
    n, seed, steps = 3, 21, 120
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **options)
    singles = [gym.make(ENV_ID, **options) for _ in range(n)]
    actions = np.random.default_rng(1).integers(venv.single_action_space.n, size=(steps, n))
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_allclose(vobs, np.array(sobs), atol=1e-6)
    done = np.zeros(n, dtype=bool)
    for t in range(steps):
        vobs, vrew, vterm, vtrunc, _ = venv.step(actions[t])
        for i, e in enumerate(singles):
            if done[i]:
                obs, _ = e.reset()
                rew, term, trunc = 0.0, False, False
            else:
                obs, rew, term, trunc, _ = e.step(actions[t, i])
            np.testing.assert_allclose(vobs[i], obs, atol=1e-5, err_msg=f"step {t} env {i}")
            assert vrew[i] == pytest.approx(rew, abs=1e-5) and vterm[i] == term and vtrunc[i] == trunc
            done[i] = term or trunc
