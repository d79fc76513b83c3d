"""Recovery files of unsaved seam edits: the autosave's file, offered back on the next launch, and the kept ones
(no Qt here).

The autosave (:mod:`graphseam_gui.autosave`) writes ``<home>/recovery/recovery.npz`` (``home`` = ``$GRAPHSEAM_HOME``
or ``~/.graphseam``) atomically: the labels ``(E,) bool``, and a JSON header naming the mesh (file path or
``demo:<seed>``), its edge count and a hash of its canonical edges so that labels are never restored onto a different
mesh. Edits the artist did not restore, discarded, or left behind by opening another mesh are never deleted: the file
is *set aside* as ``recovery-YYYYmmdd-HHMMSS.npz`` in the same folder, and File > Recover lists those.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.io.atomic import atomic_path
from core.mesh import Mesh

SCHEMA_VERSION = 1
KEPT_PREFIX = "recovery-"
MAX_HEADER_BYTES = 1 << 16
MAX_EDGES = 1 << 31
STALE_TEMP_S = 600.0
"""A temporary file of an atomic write older than this is the leftover of a write a crash interrupted."""


def app_home() -> Path:
    return Path(os.environ.get("GRAPHSEAM_HOME") or Path.home() / ".graphseam")


def recovery_dir() -> Path:
    return app_home() / "recovery"


def recovery_path() -> Path:
    return recovery_dir() / "recovery.npz"


def edges_hash(mesh: Mesh) -> str:
    return hashlib.sha1(np.ascontiguousarray(mesh.edges, dtype=np.int64).tobytes()).hexdigest()


def mesh_label(mesh_key: str) -> str:
    """How the artist knows a recovery's mesh: the file name and its folder, or "the demo character"."""
    if mesh_key.startswith("demo:"):
        return f"the demo character (seed {mesh_key[5:]})"
    path = Path(mesh_key)
    return f"{path.name} (in {path.parent})" if path.name else mesh_key


@dataclass(frozen=True)
class Recovery:
    mesh_key: str
    n_edges: int
    edges_hash: str
    labels: np.ndarray
    saved_at: float

    def matches(self, mesh: Mesh) -> bool:
        return mesh.n_edges == self.n_edges and edges_hash(mesh) == self.edges_hash

    def describe(self) -> str:
        """One line: the mesh, the seam count and when the edits were saved."""
        when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(self.saved_at))
        return f"{mesh_label(self.mesh_key)}: {int(self.labels.sum())} seam edges, saved {when}"


def save_recovery(mesh_key: str, mesh: Mesh, labels: np.ndarray, path: Path | None = None,
                  mesh_hash: str | None = None) -> Path:
    """Write the labels of ``mesh`` atomically (``mesh_hash``: its :func:`edges_hash`, when already known)."""
    path = path or recovery_path()
    header = {"schema_version": SCHEMA_VERSION, "mesh_key": mesh_key, "n_edges": int(mesh.n_edges),
              "edges_hash": mesh_hash or edges_hash(mesh), "saved_at": time.time()}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, labels=np.asarray(labels, dtype=bool), header=np.array(json.dumps(header)))
    return path


def load_recovery(path: Path | None = None) -> Recovery | None:
    """The saved state, or None when there is none or it cannot be read (a broken file is not worth an error)."""
    path = path or recovery_path()
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if data.zip.getinfo("header.npy").file_size > MAX_HEADER_BYTES:
                return None
            header = json.loads(str(data["header"]))
            n_edges = int(header["n_edges"])
            if not 0 <= n_edges <= MAX_EDGES or data.zip.getinfo("labels.npy").file_size > n_edges + 4096:
                return None  # not what this app writes: never decompress it
            labels = np.asarray(data["labels"], dtype=bool)
        if header.get("schema_version") != SCHEMA_VERSION or labels.shape != (n_edges,):
            return None
        return Recovery(str(header["mesh_key"]), int(header["n_edges"]), str(header["edges_hash"]), labels,
                        float(header["saved_at"]))
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError, zipfile.BadZipFile):
        return None


def clear_recovery(path: Path | None = None) -> None:
    (path or recovery_path()).unlink(missing_ok=True)


def kept_path(directory: Path | None = None, when: float | None = None) -> Path:
    """A free ``recovery-YYYYmmdd-HHMMSS[-N].npz`` in ``directory`` (default: the recovery folder)."""
    directory = directory or recovery_dir()
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if when is None else when))
    path, n = directory / f"{KEPT_PREFIX}{stamp}.npz", 1
    while path.exists():
        path, n = directory / f"{KEPT_PREFIX}{stamp}-{n}.npz", n + 1
    return path


def set_aside(path: Path | None = None) -> Path | None:
    """Keep the recovery file under a timestamped name (File > Recover lists it); None when there is none."""
    path = path or recovery_path()
    if not path.exists():
        return None
    target = kept_path(path.parent)
    os.replace(path, target)
    return target


def kept_recoveries(directory: Path | None = None) -> list[tuple[Path, Recovery]]:
    """The kept recovery files that can be read, newest first."""
    directory = directory or recovery_dir()
    found = [(p, load_recovery(p)) for p in directory.glob(f"{KEPT_PREFIX}*.npz")] if directory.is_dir() else []
    return sorted(((p, r) for p, r in found if r is not None), key=lambda pr: -pr[1].saved_at)


def remove_stale_temporaries(directory: Path | None = None, older_than_s: float = STALE_TEMP_S) -> int:
    """Remove the temporary files of atomic writes that a crash interrupted (``.recovery.npz.*``); how many."""
    directory = directory or recovery_dir()
    removed = 0
    for tmp in directory.glob(".recovery*.npz.*") if directory.is_dir() else ():
        try:
            if time.time() - tmp.stat().st_mtime > older_than_s:
                tmp.unlink()
                removed += 1
        except OSError:
            pass
    return removed
