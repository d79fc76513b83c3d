"""Array helpers that keep mesh-sized work linear-ish in numpy.

numpy 2.4's ``np.unique`` without ``return_*`` flags (and ``np.unique(..., axis=0)``) takes a hash-based path
that is about 100x slower than sorting on large integer arrays (measured on this project's machine: 7.5 s
against 0.04 s for 3M int64 values), which made several stages super-slow at a million faces. These helpers give
the same results through one sort.
"""

from __future__ import annotations

import numpy as np


def unique(values) -> np.ndarray:
    """Sorted unique values of ``values`` (flattened), as ``np.unique(values)`` for integer or bool arrays."""
    a = np.sort(np.asarray(values).reshape(-1))
    if len(a) < 2:
        return a
    return a[np.r_[True, a[1:] != a[:-1]]]


def unique_pairs(pairs: np.ndarray) -> np.ndarray:
    """``(K, 2)`` unique rows of the non-negative integer pairs ``pairs`` in lexicographic order, as
    ``np.unique(pairs, axis=0)``."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if not len(pairs):
        return pairs
    n = int(pairs[:, 1].max()) + 1
    key = unique(pairs[:, 0] * n + pairs[:, 1])
    return np.stack([key // n, key % n], 1)


def ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(s, s + c)`` for every start ``s`` and count ``c`` (CSR row slices at once)."""
    starts = np.asarray(starts, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if not total:
        return np.zeros(0, dtype=np.int64)
    offsets = np.repeat(starts - np.r_[0, np.cumsum(counts)[:-1]], counts)
    return np.arange(total, dtype=np.int64) + offsets
