"""Reading a mesh file's bytes with the one error message every reader gives."""

from __future__ import annotations

from pathlib import Path

from core.errors import MeshError


def read_mesh_bytes(path: Path, allow_empty: bool = False) -> bytes:
    """The whole file; :class:`MeshError` naming it when it cannot be read (or is blank, unless allowed)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MeshError(path, f"cannot read file ({exc.strerror or exc})") from None
    if not allow_empty and not raw.strip():
        raise MeshError(path, "empty file")
    return raw
