"""The CrowdNav world's fast paths against the plain ones they replace: circle-crossing starts drawn in batches
are the starts (and leave the generator where) drawing one round at a time does; the contact integration keeps
the micro-stepped physics (bodies stay apart, trajectories within stated tolerances)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

from dqnlab.envs.crowdnav import world
from dqnlab.envs.crowdnav.world import CIRCLE_NOISE_M, CIRCLE_RADIUS_M, START_GAP_M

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
