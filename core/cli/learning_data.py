"""Reading the labelled meshes named on a ``train`` / ``eval`` command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import GraphSeamError, MeshError
from core.io import find_mesh_files, load_mesh
from core.progress import report


def seam_labels(mesh, path) -> np.ndarray:
    """``(E,)`` bool labels of a loaded mesh: its label sidecar if there is one, else its UV seams.

    Raises :class:`MeshError` naming the file when it has neither (training and evaluation need labels).
    """
    try:
        from core.seams.labels import labels_for
    except ImportError:  # the sidecar reader is optional: fall back to UV seams
        labels_for = None
    labels = labels_for(mesh) if labels_for is not None else (mesh.uv_seams.copy() if mesh.has_uvs else None)
    if labels is None:
        raise MeshError(path, "has no UV map and no seam label sidecar (<file>.seams.json), so it carries no seam "
                              "labels to learn from or to evaluate against")
    return np.asarray(labels, dtype=bool)


def load_labelled(paths, group: str | None = None, what: str = "training", progress=None) -> list[tuple]:
    """``[(Mesh, seams (E,) bool), ...]`` for every mesh file in ``paths`` (files or folders, recursive)."""
    files = find_mesh_files(paths)
    if not files:
        raise GraphSeamError(f"no mesh files ({what} data) found in {', '.join(str(p) for p in paths)}")
    out = []
    for i, path in enumerate(files):
        mesh = load_mesh(path, group=group)
        out.append((mesh, seam_labels(mesh, path)))
        report(progress, f"load {what}", i + 1, len(files))
    return out


def split_holdout(pairs: list, fraction: float = 0.2) -> tuple[list, list]:
    """Train / validation split when no validation data is given: the last ``ceil(fraction * n)`` meshes (at
    least one) are held out, when there are at least two meshes; with one mesh there is no validation set."""
    if len(pairs) < 2:
        return list(pairs), []
    n_val = max(1, int(np.ceil(fraction * len(pairs))))
    n_val = min(n_val, len(pairs) - 1)
    return list(pairs[:-n_val]), list(pairs[-n_val:])


def short_name(path) -> str:
    return Path(str(path)).name
