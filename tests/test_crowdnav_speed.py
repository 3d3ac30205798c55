"""The CrowdNav world's fast paths against the plain ones they replace: circle-crossing starts drawn in batches
are the starts (and leave the generator where) drawing one round at a time does; the contact integration keeps
the micro-stepped physics (bodies stay apart, trajectories within stated tolerances)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import dqnlab.envs  # noqa: F401 - registers dqnlab/CrowdNav-v0
from dqnlab.envs.crowdnav import social_force as sf
from dqnlab.envs.crowdnav import world
from dqnlab.envs.crowdnav.world import (
    CIRCLE_NOISE_M,
    CIRCLE_RADIUS_M,
    RADIUS_M,
    START_GAP_M,
    CrowdWorld,
    settings,
)

ENV_ID = "dqnlab/CrowdNav-v0"

# ---------------------------------------------------------------- starts


def _fits_one_by_one(cand: np.ndarray, placed: np.ndarray) -> np.ndarray:
    return np.minimum(np.abs(cand[:, None] - placed[None, :]),
                      np.abs(cand[:, None] + placed[None, :])).min(axis=1) >= START_GAP_M


def _reference_circle_starts(num: int, rng: np.random.Generator) -> np.ndarray:
    """The placement as written first: one round of 16 candidates at a time, the whole grid tested at once."""
    for _ in range(10):
        placed = np.zeros(num + 1, dtype=np.complex128)
        placed[0] = -1j * CIRCLE_RADIUS_M
        for k in range(num):
            for _ in range(100):
                u = rng.random((3, 16))
                cand = CIRCLE_RADIUS_M * np.exp(2j * np.pi * u[0]) + (u[1] - 0.5 + 1j * (u[2] - 0.5)) * (
                    2 * CIRCLE_NOISE_M)
                ok = np.flatnonzero(_fits_one_by_one(cand, placed[:k + 1]))
                if ok.size:
                    placed[k + 1] = cand[ok[0]]
                    break
            else:
                grid = world._circle_grid()
                ok = np.flatnonzero(_fits_one_by_one(grid, placed[:k + 1]))
                if not ok.size:
                    break
                placed[k + 1] = grid[ok[rng.integers(ok.size)]]
        else:
            return placed[1:]
    return world._greedy_circle_starts()[:num].copy()


@pytest.mark.parametrize(("num", "seeds"), [(1, 20), (5, 40), (14, 20), (20, 10), (24, 2)])
def test_batched_circle_starts_are_the_one_round_at_a_time_starts(num, seeds):
    for seed in range(seeds):
        a, b = seeding.np_random(seed)[0], seeding.np_random(seed)[0]
        for _ in range(3):  # episodes in turn from one generator
            np.testing.assert_array_equal(world.circle_starts(num, a), _reference_circle_starts(num, b))
            assert a.bit_generator.state == b.bit_generator.state, (num, seed)
    assert a.random() == b.random()


def test_the_grid_fallback_and_restarts_are_the_reference_ones():
    # 22 pedestrians need the grid in most resets (and restart the draws in some): the same starts there
    calls = {"grid": 0}
    original = world._exclude_near

    def counting(free, p):
        calls["grid"] += 1
        original(free, p)

    world._exclude_near = counting
    try:
        for seed in range(6):
            a, b = seeding.np_random(seed)[0], seeding.np_random(seed)[0]
            np.testing.assert_array_equal(world.circle_starts(22, a), _reference_circle_starts(22, b))
            assert a.bit_generator.state == b.bit_generator.state
    finally:
        world._exclude_near = original
    assert calls["grid"] > 0


def test_the_grid_rows_tested_hold_every_candidate_within_the_gap():
    # _exclude_near tests only the rows near p and -p: the same flags as the whole grid tested
    rng = np.random.default_rng(3)
    grid = world._circle_grid()
    pts = CIRCLE_RADIUS_M * np.exp(2j * np.pi * rng.random(300)) + (rng.random(300) - 0.5 + 1j * (
        rng.random(300) - 0.5)) * (2 * CIRCLE_NOISE_M)
    pts = np.concatenate([pts, [-4j, 4j, 4.71 + 0.0j, 3.29j]])
    for p in pts:
        free = np.ones(grid.size, dtype=bool)
        world._exclude_near(free, p)
        np.testing.assert_array_equal(free, _fits_one_by_one(grid, np.array([p])))
        assert not free.all()


def test_fits_circle_decides_as_abs_at_any_size():
    rng = np.random.default_rng(5)
    for c, k in ((16, 3), (16, 21), (1600, 21)):
        cand = rng.normal(0, 3, c) + 1j * rng.normal(0, 3, c)
        placed = rng.normal(0, 3, k) + 1j * rng.normal(0, 3, k)
        np.testing.assert_array_equal(world._fits_circle(cand, placed), _fits_one_by_one(cand, placed))
    # candidates at the gap to the last bit, where squared distances alone could decide otherwise than abs
    theta = rng.random(2000) * 2 * np.pi
    cand = 4.0 + START_GAP_M * np.exp(1j * theta) + rng.normal(0, 1e-12, 2000)
    placed = np.array([4.0 + 0.0j, 20.0 + 0.0j])
    fits = world._fits_circle(cand, placed)
    np.testing.assert_array_equal(fits, _fits_one_by_one(cand, placed))
    assert 0 < fits.sum() < fits.size


# ---------------------------------------------------------------- contact


def _reference_body_contact(pos, vel, not_self, walls=None):
    """The contact force as written first (complex products, NumPy's pairwise sums)."""
    r = pos[..., :, None] - pos[:, None, :]
    d = np.abs(r) + (1.0 - not_self)
    g = np.maximum(2 * RADIUS_M - d, 0.0) * not_self
    out = np.zeros(pos.shape, dtype=np.complex128)
    if g.any():
        n = r / d
        slide = ((vel[:, None, :] - vel[..., :, None]) * np.conj(n)).imag
        out += (n * (g * sf.BODY_K + 1j * (np.minimum(g, sf.FRICTION_OVERLAP_MAX_M) * sf.FRICTION_KAPPA) * slide)
                ).sum(axis=2)
    if walls is not None:
        seg_a, seg_d, seg_dd = walls
        rel = pos[:, :, None] - seg_a[:, None, :]
        u = np.clip((rel * np.conj(seg_d[:, None, :])).real / seg_dd[:, None, :], 0.0, 1.0)
        away = rel - u * seg_d[:, None, :]
        dw = np.maximum(np.abs(away), 1e-9)
        gw = np.maximum(RADIUS_M - dw, 0.0)
        if gw.any():
            n = away / dw
            vt = (vel[..., None] * np.conj(n)).imag
            out += (n * (gw * sf.BODY_K - 1j * (np.minimum(gw, sf.FRICTION_OVERLAP_MAX_M) * sf.FRICTION_KAPPA)
                         * vt)).sum(axis=2)
    return out


def _reference_integrate(pos, vel, goal, v0, walking, dt, substeps, walls=None):
    """The contact integration as written first: the contact test in every world at every sub-step, and the
    micro-steps over all pairs of the worlds that touch (NumPy's pairwise sum of each one's terms)."""
    n_ped = pos.shape[1]
    h = dt / substeps
    vmax = sf.SPEED_CAP * v0
    not_self = 1.0 - np.eye(n_ped, dtype=np.float32)
    not_self_peds = 1.0 - np.eye(n_ped)
    micro = max(1, int(np.ceil(h / sf.CONTACT_STEP_S - 1e-9)))
    hc = h / micro
    desired_speed = (np.where(walking, v0, 0.0) / sf.TAU_S)[..., None]
    for _ in range(substeps):
        to_goal = goal - pos
        direction = to_goal / np.maximum(np.hypot(to_goal[..., 0], to_goal[..., 1]), 1e-9)[..., None]
        acc = desired_speed * direction - vel * (1.0 / sf.TAU_S)
        acc += sf.pedestrian_repulsion(pos, pos, vel, direction, not_self)
        if walls is not None:
            acc += sf.wall_repulsion(pos, *walls)
        p0, v0_ = pos.copy(), vel.copy()
        vel += h * acc
        speed = np.hypot(vel[..., 0], vel[..., 1])
        vel *= np.minimum(1.0, vmax / np.maximum(speed, 1e-9))[..., None]
        pos += h * vel
        touch = sf._touching(p0, pos, walls)
        if touch.any():
            idx = np.flatnonzero(touch)
            p = p0[idx, :, 0] + 1j * p0[idx, :, 1]
            v = v0_[idx, :, 0] + 1j * v0_[idx, :, 1]
            a = acc[idx, :, 0] + 1j * acc[idx, :, 1]
            cap = vmax[idx]
            w = None if walls is None else (walls[0][idx, :, 0] + 1j * walls[0][idx, :, 1],
                                            walls[1][idx, :, 0] + 1j * walls[1][idx, :, 1], walls[2][idx])
            for _ in range(micro):
                v += hc * (a + _reference_body_contact(p, v, not_self_peds, w))
                v *= np.minimum(1.0, cap / np.maximum(np.abs(v), 1e-9))
                p += hc * v
            pos[idx, :, 0], pos[idx, :, 1] = p.real, p.imag
            vel[idx, :, 0], vel[idx, :, 1] = v.real, v.imag


def _crowd(n: int, peds: int, seed: int = 0, **options) -> CrowdWorld:
    w = CrowdWorld(settings(num_pedestrians=peds, **options), n)
    for i in range(n):
        w.reset_world(i, seeding.np_random(seed + i)[0])
    return w


def _paths(integrate, w: CrowdWorld, steps: int) -> np.ndarray:
    pos, vel = w.ped.copy(), w.ped_vel.copy()
    walls = (w.seg_a, w.seg_d, w.seg_dd) if w.s.num_segments else None
    out = []
    for _ in range(steps):
        integrate(pos, vel, w.ped_goal, w.ped_v0, w.ped_walking, w.s.time_step_s, w.s.substeps, walls)
        out.append(pos.copy())
    return np.array(out)


def _complex(path: np.ndarray) -> np.ndarray:
    return path[..., 0] + 1j * path[..., 1]


@pytest.mark.parametrize(("n", "peds", "options"), [(1, 5, {}), (12, 5, {}), (6, 9, {}), (2, 10, {}),
                                                    (4, 10, {"scenario": "room"})])
def test_up_to_ten_pedestrians_the_contact_is_the_micro_stepped_one_to_the_bit(n, peds, options):
    w = _crowd(n, peds, **options)
    reference = _paths(_reference_integrate, w, 60)
    np.testing.assert_array_equal(_paths(sf.integrate, w, 60), reference)
    gaps = np.abs(_complex(reference)[..., :, None] - _complex(reference)[..., None, :])
    gaps[..., np.arange(peds), np.arange(peds)] = np.inf
    assert gaps.min() < 2 * RADIUS_M  # the scenes have contacts: the micro-steps ran


@pytest.mark.parametrize(("n", "peds", "options"), [(16, 20, {}), (1, 11, {}), (4, 14, {"scenario": "room"})])
def test_larger_crowds_step_as_the_micro_stepped_one_within_rounding(n, peds, options):
    # along the first integration's own path, a step of this one from the same state: 1e-12 m and m/s at most
    # (in-order sums and no complex-by-complex products where it had NumPy's); a crowd in contact is chaotic
    # (rounding differences grow about tenfold a step), so whole episodes part after some seconds
    w = _crowd(n, peds, **options)
    walls = (w.seg_a, w.seg_d, w.seg_dd) if w.s.num_segments else None
    pos, vel = w.ped.copy(), w.ped_vel.copy()
    worst, touched = 0.0, False
    for _ in range(60):
        mine_pos, mine_vel = pos.copy(), vel.copy()
        sf.integrate(mine_pos, mine_vel, w.ped_goal, w.ped_v0, w.ped_walking, 0.25, 2, walls)
        _reference_integrate(pos, vel, w.ped_goal, w.ped_v0, w.ped_walking, 0.25, 2, walls)
        worst = max(worst, np.abs(mine_pos - pos).max(), np.abs(mine_vel - vel).max())
        gaps = np.abs(_complex(pos)[..., :, None] - _complex(pos)[..., None, :])
        gaps[..., np.arange(peds), np.arange(peds)] = np.inf
        touched |= gaps.min() < 2 * RADIUS_M
    assert touched  # the scenes have contacts: the micro-steps ran
    assert worst < 1e-12


def test_neighbour_lists_give_the_all_pairs_numbers_and_worlds_do_not_mix(monkeypatch):
    # one world alone takes all pairs; 64 together take neighbour lists: the same numbers, world by world (the
    # first integration's pairwise sums parted worlds 0, 5, 11 and 15 of these 64 from the same worlds alone)
    together = _paths(sf.integrate, _crowd(64, 20), 40)
    for i in (0, 5, 11, 15):
        alone = _paths(sf.integrate, _crowd(1, 20, seed=i), 40)
        np.testing.assert_array_equal(together[:, i], alone[:, 0])
    monkeypatch.setattr(sf, "_DENSE_MAX", 10 ** 9)  # all pairs for the 64 as well
    np.testing.assert_array_equal(_paths(sf.integrate, _crowd(64, 20), 40), together)


def test_the_neighbour_lists_hold_every_pair_that_can_touch():
    # pedestrians at random, speeds at the cap: the lists miss no pair that comes within two radii in the
    # micro-steps, whose speeds never exceed the cap
    rng = np.random.default_rng(2)
    p = (rng.random((50, 20)) + 1j * rng.random((50, 20))) * 3.0
    cap = rng.uniform(0.4, 3.0, (50, 20))
    nbr, pad = sf._contact_neighbours(p, cap, 0.125)
    listed = np.zeros((50, 20, 20), dtype=bool)
    np.put_along_axis(listed, nbr, pad == 0, axis=2)
    apart = np.abs(p[..., :, None] - p[:, None, :])
    can = apart - 0.125 * (cap[..., :, None] + cap[:, None, :]) < 2 * RADIUS_M
    can[:, np.arange(20), np.arange(20)] = False
    assert (listed == can).all() and can.any()
    assert (nbr[pad == 1] == np.broadcast_to(np.arange(20)[None, :, None], nbr.shape)[pad == 1]).all()


def test_the_contact_test_is_skipped_only_where_nothing_can_touch():
    # dense random crowds stepped once: wherever the full contact test finds a touch, the world was tested
    rng = np.random.default_rng(4)
    for peds in (2, 5, 20):
        pos = rng.random((200, peds, 2)) * np.sqrt(peds) * 0.9
        vel = rng.normal(0, 1.0, (200, peds, 2))
        goal = rng.random((200, peds, 2)) * 8 - 4
        v0 = rng.uniform(0.3, 2.0, (200, peds))
        walking = np.ones((200, peds), dtype=bool)
        ref_pos, ref_vel = pos.copy(), vel.copy()
        sf.integrate(pos, vel, goal, v0, walking, 0.125, 1)
        _reference_integrate(ref_pos, ref_vel, goal, v0, walking, 0.125, 1)
        if peds <= sf._FIRST_FORM_MAX:
            np.testing.assert_array_equal(pos, ref_pos)
        else:
            np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-12)


def test_a_dense_crowd_of_twenty_does_not_pass_through_itself():
    w = _crowd(32, 20)
    path = _complex(_paths(sf.integrate, w, 60))  # 15 s: through the middle
    gaps = np.abs(path[..., :, None] - path[..., None, :])
    gaps[..., np.arange(20), np.arange(20)] = np.inf
    least = gaps.min(axis=(0, 2, 3))  # per world over the episode
    assert np.median(least) >= 2 * RADIUS_M - 0.05
    assert least.min() >= 2 * RADIUS_M - 0.15


def test_the_vector_env_of_twenty_pedestrians_plays_the_single_envs():
    # the worlds in contact together take the neighbour lists, a single env all pairs: the same episodes
    n, steps = 12, 30
    venv = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", num_pedestrians=20)
    singles = [gym.make(ENV_ID, num_pedestrians=20) for _ in range(n)]
    venv.reset(seed=3)
    for i, e in enumerate(singles):
        e.reset(seed=3 + i)
    actions = np.random.default_rng(0).integers(21, size=(steps, n))
    done = np.zeros(n, dtype=bool)
    for t in range(steps):
        vobs, vrew, vterm, vtrunc, _ = venv.step(actions[t])
        for i, e in enumerate(singles):
            if done[i]:  # NEXT_STEP autoreset
                obs, rew, term, trunc = e.reset()[0], 0.0, False, False
            else:
                obs, rew, term, trunc, _ = e.step(actions[t, i])
            np.testing.assert_array_equal(vobs[i], obs, err_msg=f"step {t} env {i}")
            assert vrew[i] == rew and vterm[i] == term and vtrunc[i] == trunc
            done[i] = term or trunc


def test_the_large_crowd_contact_is_the_first_within_rounding_and_the_same_for_any_number_of_worlds():
    # NumPy's complex products of large arrays round otherwise than of small ones: the first form parts a world
    # of 40 or more stepped together from the same world alone; the large-crowd form does not
    rng = np.random.default_rng(6)
    parted = 0
    for k, peds in ((1, 11), (3, 12), (40, 20), (64, 20)):
        pos = (rng.random((k, peds)) + 1j * rng.random((k, peds))) * np.sqrt(peds) * 0.55
        vel = rng.normal(size=(k, peds)) + 1j * rng.normal(size=(k, peds))
        seg = rng.normal(size=(k, 4)) + 1j * rng.normal(size=(k, 4))
        walls = (pos[:, :4] + 0.1, seg, np.abs(seg) ** 2)
        not_self = 1.0 - np.eye(peds)
        mine = sf._pedestrian_contact(pos, vel, not_self) + sf._wall_contact(pos, vel, walls)
        first = _reference_body_contact(pos, vel, not_self, walls)
        assert np.abs(mine).max() > 1.0  # bodies in contact
        np.testing.assert_allclose(mine, first, rtol=1e-12, atol=1e-9)
        for i in range(k):
            one = (walls[0][i:i + 1], walls[1][i:i + 1], walls[2][i:i + 1])
            alone = sf._pedestrian_contact(pos[i:i + 1], vel[i:i + 1], not_self) + sf._wall_contact(
                pos[i:i + 1], vel[i:i + 1], one)
            np.testing.assert_array_equal(mine[i], alone[0])
            parted += not np.array_equal(first[i], _reference_body_contact(pos[i:i + 1], vel[i:i + 1], not_self,
                                                                           one)[0])
    assert parted > 0  # the first form's numbers did depend on the batch here


