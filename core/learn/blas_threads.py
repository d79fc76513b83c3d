"""numpy's OpenBLAS thread count for a block of code: the numpy backend's matrix products are small (``(N, 32) x
(32, 32)``), where threads save little on idle cores and cost several times the work on busy ones (OpenBLAS's
threads spin while descheduled: bench/results/startup.md measures both).

:func:`blas_threads` sets the count of the OpenBLAS that numpy itself loaded (found beside the numpy package, as
manylinux and macOS wheels ship it) through its ``openblas_set_num_threads`` and restores it afterwards, as
``threadpoolctl`` would. Where numpy uses another BLAS, or the library cannot be found, it changes nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os

_API: list = []
"""``[(get, set)]`` once looked up (empty list inside: not found)."""


def _find() -> tuple | None:
    import numpy as np

    here = os.path.dirname(np.__file__)
    candidates = sorted(glob.glob(os.path.join(here, os.pardir, "numpy.libs", "*openblas*"))
                        + glob.glob(os.path.join(here, ".dylibs", "*openblas*")))
    for path in candidates:
        try:
            lib = ctypes.CDLL(path)  # numpy loaded it already: the same library, not a second copy
        except OSError:
            continue
        for prefix, suffix in (("scipy_", "64_"), ("", "64_"), ("scipy_", ""), ("", "")):
            get = getattr(lib, f"{prefix}openblas_get_num_threads{suffix}", None)
            put = getattr(lib, f"{prefix}openblas_set_num_threads{suffix}", None)
            if get is not None and put is not None:
                get.restype, get.argtypes = ctypes.c_int, []
                put.restype, put.argtypes = None, [ctypes.c_int]
                return get, put
    return None


def _api() -> tuple | None:
    if not _API:
        try:
            _API.append(_find())
        except Exception:  # an unusual numpy layout: leave threading alone
            _API.append(None)
    return _API[0]


def current() -> int | None:
    """numpy's OpenBLAS thread count, or None when it cannot be read."""
    api = _api()
    return None if api is None else int(api[0]())


def limit(n: int) -> bool:
    """Set numpy's OpenBLAS to ``n`` threads from now on, for a process that owns fewer cores than the machine (a
    batch worker of one CPU: numpy was imported, and its thread pool sized, before the process learned that, so
    ``OPENBLAS_NUM_THREADS`` comes too late). Returns whether it could."""
    api = _api()
    if api is None:
        return False
    api[1](max(1, int(n)))
    return True


@contextlib.contextmanager
def blas_threads(n: int | None):
    """Run the block with numpy's OpenBLAS on ``n`` threads (None: as it is)."""
    api = _api() if n is not None else None
    if api is None:
        yield
        return
    previous = int(api[0]())
    if previous == int(n):
        yield
        return
    api[1](max(1, int(n)))
    try:
        yield
    finally:
        api[1](previous)
