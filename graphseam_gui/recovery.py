"""Autosave of seam edits to a recovery file, offered back on the next launch after a crash (no Qt here).

One file, ``<home>/recovery/recovery.npz`` (``home`` = ``$GRAPHSEAM_HOME`` or ``~/.graphseam``), written atomically:
the labels ``(E,) bool``, and a JSON header naming the mesh (file path or ``demo:<seed>``), its edge count and a
hash of its canonical edges so that labels are never restored onto a different mesh. A clean exit deletes it.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.io.atomic import atomic_path
from core.mesh import Mesh

SCHEMA_VERSION = 1


def app_home() -> Path:
    return Path(os.environ.get("GRAPHSEAM_HOME") or Path.home() / ".graphseam")


def recovery_path() -> Path:
    return app_home() / "recovery" / "recovery.npz"


def edges_hash(mesh: Mesh) -> str:
    return hashlib.sha1(np.ascontiguousarray(mesh.edges, dtype=np.int64).tobytes()).hexdigest()


@dataclass(frozen=True)
class Recovery:
    mesh_key: str
    n_edges: int
    edges_hash: str
    labels: np.ndarray
    saved_at: float

    def matches(self, mesh: Mesh) -> bool:
        return mesh.n_edges == self.n_edges and edges_hash(mesh) == self.edges_hash


def save_recovery(mesh_key: str, mesh: Mesh, labels: np.ndarray, path: Path | None = None) -> Path:
    path = path or recovery_path()
    header = {"schema_version": SCHEMA_VERSION, "mesh_key": mesh_key, "n_edges": int(mesh.n_edges),
              "edges_hash": edges_hash(mesh), "saved_at": time.time()}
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
            header = json.loads(str(data["header"]))
            labels = np.asarray(data["labels"], dtype=bool)
        if header.get("schema_version") != SCHEMA_VERSION or len(labels) != header["n_edges"]:
            return None
        return Recovery(header["mesh_key"], int(header["n_edges"]), header["edges_hash"], labels,
                        float(header["saved_at"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def clear_recovery(path: Path | None = None) -> None:
    (path or recovery_path()).unlink(missing_ok=True)
