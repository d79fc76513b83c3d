"""Reading a mesh file's bytes with the one error message every reader gives."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from core.errors import MeshError


def read_mesh_bytes(path: Path, allow_empty: bool = False) -> bytes:
    """The whole file; :class:`MeshError` naming it when it cannot be read, is not a regular file (a FIFO or a
    device would block or never end) or is blank (unless allowed)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise MeshError(path, f"cannot read file ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise MeshError(path, "not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read()
    except OSError as exc:
        raise MeshError(path, f"cannot read file ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if not allow_empty and not raw.strip():
        raise MeshError(path, "empty file")
    return raw
