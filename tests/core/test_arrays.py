import numpy as np

from core.arrays import ranges, unique, unique_pairs


def test_unique_matches_numpy():
    rng = np.random.default_rng(0)
    for a in (rng.integers(0, 50, 200), rng.integers(0, 10**12, 1000), np.zeros(0, np.int64), np.array([3]),
              rng.integers(0, 5, (20, 3)), rng.random(30) > 0.5):
        assert np.array_equal(unique(a), np.unique(a))


def test_unique_pairs_and_ranges():
    rng = np.random.default_rng(1)
    p = rng.integers(0, 7, (300, 2))
    assert np.array_equal(unique_pairs(p), np.unique(p, axis=0))
    assert unique_pairs(np.zeros((0, 2), np.int64)).shape == (0, 2)
    assert np.array_equal(ranges(np.array([5, 0, 9]), np.array([2, 0, 3])), [5, 6, 9, 10, 11])
    assert len(ranges(np.array([1]), np.array([0]))) == 0
