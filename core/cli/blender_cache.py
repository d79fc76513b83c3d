"""Seam probabilities kept between ``graphseam blender predict`` runs on the same mesh and model.

An artist moves a slider and predicts again: the network's probabilities are the same, only post-processing
changes. The cache key is a hash of the mesh's positions and triangles and of the model folder (path, and size and
modification time of its files), so an edited mesh or a retrained model never reuses old probabilities.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from core.io.atomic import atomic_path
from core.learn.config import CONFIG_FILE
from core.mesh import Mesh

KEEP = 16
"""Cached meshes kept; the least recently written beyond that are removed."""


class ProbabilityCache:
    """The cache file of ``mesh`` and ``model_dir`` in ``folder`` (None: no cache)."""

    def __init__(self, folder: str | Path | None, mesh: Mesh, model_dir: Path):
        self.path = None
        self.n_edges = mesh.n_edges
        if folder is None:
            return
        key = hashlib.sha1()
        key.update(np.ascontiguousarray(mesh.vertices).tobytes())
        key.update(np.ascontiguousarray(mesh.faces).tobytes())
        key.update(str(Path(model_dir).resolve()).encode())
        try:
            for f in sorted(Path(model_dir).iterdir()):
                st = f.stat()
                key.update(f"{f.name}:{st.st_size}:{st.st_mtime_ns}".encode())
        except OSError:
            return  # no model folder: nothing to key on (loading the model says what is wrong)
        if not (Path(model_dir) / CONFIG_FILE).is_file():
            return
        self.path = Path(folder) / f"{key.hexdigest()}.npz"

    def load(self) -> np.ndarray | None:
        """The cached ``(E,)`` probabilities, or None (none yet, or unreadable: then they are computed again)."""
        if self.path is None or not self.path.is_file():
            return None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                values = np.asarray(z["probabilities"], dtype=np.float64)
        except (OSError, ValueError, KeyError):
            return None
        return values if values.shape == (self.n_edges,) else None

    def store(self, probabilities: np.ndarray) -> None:
        if self.path is None:
            return
        with atomic_path(self.path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, probabilities=np.asarray(probabilities, dtype=np.float64))
        files = sorted(self.path.parent.glob("*.npz"), key=lambda p: p.stat().st_mtime_ns, reverse=True)
        for old in files[KEEP:]:
            old.unlink(missing_ok=True)
