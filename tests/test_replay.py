import numpy as np
import pytest

from dqnlab.replay import UniformReplay


def _fill(buf, start, n):
    obs = np.arange(start, start + n, dtype=np.float32)[:, None].repeat(3, axis=1)
    buf.add(obs, np.arange(start, start + n) % 4, np.arange(start, start + n, dtype=np.float32), obs + 1,
            np.arange(start, start + n) % 5 == 0, np.arange(start, start + n) % 7 == 0)


def test_shapes_and_fields():
    buf = UniformReplay(10, (3,), np.float32, gamma=0.9)
    _fill(buf, 0, 4)
    assert len(buf) == 4 and buf.pos == 4
    b = buf.sample(6, np.random.default_rng(0))
    assert b.obs.shape == (6, 3) and b.next_obs.shape == (6, 3) and b.action.shape == (6,)
    assert b.obs.dtype == np.float32 and b.terminated.dtype == np.bool_
    np.testing.assert_array_equal(b.next_obs, b.obs + 1)
    np.testing.assert_array_equal(b.reward, b.obs[:, 0])
    np.testing.assert_array_equal(b.weights, 1.0)
    np.testing.assert_allclose(b.discount, 0.9)
    assert set(b.indices) <= {0, 1, 2, 3}


def test_wraps_around_keeping_the_newest():
    buf = UniformReplay(5, (3,), np.float32, gamma=0.99)
    _fill(buf, 0, 4)
    _fill(buf, 4, 3)  # 7 written into 5 slots
    assert len(buf) == 5 and buf.pos == 2
    assert sorted(buf.obs[:, 0].tolist()) == [2, 3, 4, 5, 6]
    _fill(buf, 7, 12)  # more than capacity in one add
    assert sorted(buf.obs[:, 0].tolist()) == [14, 15, 16, 17, 18]


def test_terminated_and_truncated_kept_apart():
    buf = UniformReplay(50, (3,), np.float32, gamma=0.99)
    _fill(buf, 0, 40)
    t = buf.obs[:40, 0].astype(int)
    np.testing.assert_array_equal(buf.terminated[:40], t % 5 == 0)
    np.testing.assert_array_equal(buf.truncated[:40], t % 7 == 0)
    b = buf.sample(200, np.random.default_rng(1))
    np.testing.assert_array_equal(b.terminated, b.obs[:, 0].astype(int) % 5 == 0)


def test_state_round_trip():
    buf = UniformReplay(8, (3,), np.float32, gamma=0.99)
    _fill(buf, 0, 11)
    other = UniformReplay(8, (3,), np.float32, gamma=0.99)
    other.load_state_arrays(buf.state_arrays())
    assert other.pos == buf.pos and other.size == buf.size
    np.testing.assert_array_equal(other.obs, buf.obs)
    a, b = buf.sample(16, np.random.default_rng(3)), other.sample(16, np.random.default_rng(3))
    np.testing.assert_array_equal(a.obs, b.obs)


def test_empty_buffer_refuses_to_sample():
    with pytest.raises(ValueError, match="empty"):
        UniformReplay(4, (3,), np.float32, 0.9).sample(2, np.random.default_rng(0))


def test_shared_uniform_columns_are_read_only():
    """A uniform batch's discount and weights are one cached array per batch size: a write must raise, not
    change every later batch."""
    buf = UniformReplay(8, (3,), np.float32, 0.9)
    for _ in range(4):
        buf.add(np.zeros((1, 3), np.float32), np.zeros(1, np.int64), np.ones(1, np.float32),
                np.zeros((1, 3), np.float32), np.zeros(1, bool), np.zeros(1, bool))
    a = buf.sample(4, np.random.default_rng(0))
    for column in (a.discount, a.weights):
        with pytest.raises(ValueError, match="read-only"):
            column[0] = 0.0
        with pytest.raises(ValueError, match="read-only"):
            column *= 2
    b = buf.sample(4, np.random.default_rng(1))
    assert b.weights.tolist() == [1.0] * 4 and np.allclose(b.discount, 0.9)
