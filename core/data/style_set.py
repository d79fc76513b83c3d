"""A style set: a folder of labelled meshes in one artist's seam style, and the models trained on it.

Layout::

    STYLE_SET/
      style_set.json              {"schema_version": 1, "active_model": NAME or null}
      meshes/NAME.obj             the mesh with vt from an unwrap cut at its seams (any DCC tool or the CLI reads it)
      meshes/NAME.obj.seams.json  the exact seam labels: the label sidecar of :mod:`core.seams.labels`
      models/NAME/                checkpoint folders written by core.learn.checkpoint.save_model

The OBJ's own UV seams can hold extra cuts that flattening needed (a closed shell is opened to a disc), so the
labels live in the sidecar, at the default sidecar path: ``core.seams.labels.labels_for`` (and so ``graphseam train
STYLE_SET/meshes``) reads the exact labels. An entry whose sidecar matches its mesh only in part is an error.

Every file is written atomically (:mod:`core.io.atomic`).
"""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from core.learn.config import CONFIG_FILE
from core.errors import GraphSeamError
from core.io import load_mesh
from core.io.atomic import atomic_write_json
from core.io.obj import write_obj
from core.seams.labels import load_seam_labels, save_seam_labels, sidecar_path
from core.mesh import Mesh, check_edge_array

SCHEMA_VERSION = 1
MANIFEST = "style_set.json"
_NAME_RE = re.compile(r"[^A-Za-z0-9._-]+")


class StyleSetError(GraphSeamError):
    """A style-set folder, entry or label sidecar that cannot be used."""


@dataclass(frozen=True)
class StyleEntry:
    """One labelled mesh of a style set."""

    name: str
    mesh_path: Path
    labels_path: Path
    n_edges: int
    seam_edges: int


@dataclass(frozen=True)
class ModelEntry:
    """One model trained on a style set; ``metadata`` is the checkpoint's JSON metadata (never unpickled)."""

    name: str
    path: Path
    metadata: dict = field(default_factory=dict)


def safe_name(name: str) -> str:
    """A file-name-safe entry name: runs of other characters become ``_``; never empty."""
    cleaned = _NAME_RE.sub("_", Path(str(name)).stem).strip("._")
    return cleaned or "mesh"


class StyleSet:
    """The style-set folder at ``root`` (created on first write)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise StyleSetError(f"{self.root}: a style set must be a folder")

    @property
    def meshes_dir(self) -> Path:
        return self.root / "meshes"

    @property
    def models_dir(self) -> Path:
        return self.root / "models"

    # --- labelled meshes ---------------------------------------------------------------------------------------

    def entries(self) -> list[StyleEntry]:
        """Labelled meshes, sorted by name (an OBJ without its sidecar is not an entry)."""
        out = []
        if not self.meshes_dir.is_dir():
            return out
        for obj in sorted(self.meshes_dir.glob("*.obj")):
            sidecar = sidecar_path(obj)
            if not sidecar.is_file():
                continue
            try:
                data = json.loads(sidecar.read_text(encoding="utf-8"))
                n_edges, seam_edges = int(data["edge_count"]), int(data["seam_count"])
            except (OSError, ValueError, KeyError, TypeError):
                n_edges, seam_edges = -1, -1  # listed, but opening it will say what is wrong
            out.append(StyleEntry(obj.stem, obj, sidecar, n_edges, seam_edges))
        return out

    def names(self) -> list[str]:
        return [e.name for e in self.entries()]

    def entry(self, name: str) -> StyleEntry:
        for e in self.entries():
            if e.name == name:
                return e
        raise StyleSetError(f"{self.root}: no labelled mesh named {name!r} (have: {', '.join(self.names()) or 'none'})")

    def add(self, mesh: Mesh, labels: np.ndarray, corner_uvs: np.ndarray, name: str | None = None,
            replace: bool = False) -> StyleEntry:
        """Save ``mesh`` with its seam ``labels (E,)`` and a UV map ``corner_uvs (F,3,2)`` cut at (at least) them.

        The name defaults to the mesh's; an existing name gets a numeric suffix unless ``replace``.
        """
        labels = check_edge_array(mesh, labels, "seam labels").astype(bool)
        corner_uvs = np.asarray(corner_uvs, dtype=np.float64)
        if corner_uvs.shape != (mesh.n_faces, 3, 2):
            raise StyleSetError(f"corner UVs must have shape ({mesh.n_faces}, 3, 2), got {corner_uvs.shape}")
        if not np.isfinite(corner_uvs).all():
            raise StyleSetError(f"the UV map of {mesh.name} has NaN or infinite values; not saved")
        base = safe_name(name or mesh.name)
        taken = set(self.names())
        final = base
        if not replace:
            k = 2
            while final in taken:
                final, k = f"{base}_{k}", k + 1
        obj = self.meshes_dir / f"{final}.obj"
        sidecar = sidecar_path(obj)
        write_obj(obj, mesh, corner_uvs=corner_uvs, group=final)
        save_seam_labels(sidecar, mesh, labels)
        return StyleEntry(final, obj, sidecar, mesh.n_edges, int(labels.sum()))

    def load(self, name: str) -> tuple[Mesh, np.ndarray]:
        """The mesh of entry ``name`` and its labels ``(E,) bool``."""
        e = self.entry(name)
        mesh = load_mesh(e.mesh_path)
        return mesh, load_seam_labels(mesh, e.labels_path, on_unmatched="error")

    def remove(self, name: str) -> None:
        e = self.entry(name)
        e.labels_path.unlink(missing_ok=True)
        e.mesh_path.unlink(missing_ok=True)

    def training_pairs(self) -> list[tuple[Mesh, np.ndarray]]:
        """Every entry as ``(Mesh, labels)``, the input of ``core.learn.training.train``."""
        return [self.load(n) for n in self.names()]

    # --- models ------------------------------------------------------------------------------------------------

    def models(self) -> list[ModelEntry]:
        """Model folders (those with a checkpoint config file), oldest first."""
        out = []
        if not self.models_dir.is_dir():
            return out
        for d in sorted(p for p in self.models_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
            config = d / CONFIG_FILE
            if not config.is_file():
                continue
            try:
                metadata = json.loads(config.read_text(encoding="utf-8")).get("metadata", {})
            except (OSError, ValueError, AttributeError):
                metadata = {}
            out.append(ModelEntry(d.name, d, metadata if isinstance(metadata, dict) else {}))
        return out

    def new_model_dir(self) -> Path:
        """A fresh, not yet existing folder for the next trained model (named by UTC time)."""
        stamp = datetime.now(timezone.utc).strftime("model-%Y%m%d-%H%M%S")
        path, k = self.models_dir / stamp, 2
        while path.exists():
            path, k = self.models_dir / f"{stamp}-{k}", k + 1
        return path

    def _manifest(self) -> dict:
        path = self.root / MANIFEST
        if not path.is_file():
            return {"schema_version": SCHEMA_VERSION, "active_model": None}
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise StyleSetError(f"{path}: unreadable style-set manifest ({exc})") from None
        if not isinstance(data, dict) or data.get("schema_version") != SCHEMA_VERSION:
            raise StyleSetError(f"{path}: unsupported style-set manifest (schema_version must be {SCHEMA_VERSION})")
        return data

    @property
    def active_model(self) -> ModelEntry | None:
        name = self._manifest().get("active_model")
        return next((m for m in self.models() if m.name == name), None)

    def set_active_model(self, name: str | None) -> None:
        if name is not None and name not in {m.name for m in self.models()}:
            raise StyleSetError(f"{self.models_dir}: no model named {name!r}")
        data = self._manifest()
        data["active_model"] = name
        atomic_write_json(self.root / MANIFEST, data)

    def remove_model(self, name: str) -> None:
        model = next((m for m in self.models() if m.name == name), None)
        if model is None:
            raise StyleSetError(f"{self.models_dir}: no model named {name!r}")
        if self._manifest().get("active_model") == name:
            self.set_active_model(None)
        shutil.rmtree(model.path)
