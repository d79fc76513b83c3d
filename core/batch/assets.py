"""The inputs of a batch and where their outputs go.

An asset is one mesh file. Its **name** (the stem of its files in the output folder) is the file's stem, made unique
with a short hash of its path when two inputs share a stem; the manifest keeps it, so it never changes between
runs. Its **input hash** covers the file and its seam label sidecar (``<file>.seams.json``, which the report's
``against_labels`` reads); the **settings hash** covers the model's files and every setting that changes the
outputs. An asset is done when both hashes match the manifest's and its files are there.

Output folder layout::

    DIR/manifest.sqlite          the manifest (core.batch.manifest)
    DIR/maps/NAME.obj|.glb       the UV-mapped mesh
    DIR/reports/NAME.json        the pipeline's report (core.pipeline.PipelineResult.report)
    DIR/thumbs/NAME.png          the UV layout, faces coloured by area distortion
    DIR/summary.json, summary.csv, summary.html
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

from core.errors import GraphSeamError
from core.io import MESH_SUFFIXES, find_mesh_files

FORMATS = ("obj", "glb")
SUBFOLDERS = ("maps", "reports", "thumbs")
SUMMARY_FILES = ("summary.json", "summary.csv", "summary.html")
MANIFEST_FILE = "manifest.sqlite"
_CHUNK = 1 << 20


def collect_inputs(paths) -> list[Path]:
    """The mesh files of ``paths`` (files, and folders searched recursively), resolved, without duplicates, in
    the order given. Raises :class:`GraphSeamError` naming the first path that does not exist, a file that is
    not a mesh by its suffix, or a folder without meshes."""
    found: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise GraphSeamError(f"{p}: file not found")
        if p.is_dir():
            files = find_mesh_files([p])
            if not files:
                raise GraphSeamError(f"{p}: folder holds no mesh files ({', '.join(MESH_SUFFIXES)})")
        elif p.suffix.lower() not in MESH_SUFFIXES:
            raise GraphSeamError(f"{p}: unsupported file type {p.suffix or '(no suffix)'!r} "
                                 f"(use one of {', '.join(MESH_SUFFIXES)})")
        else:
            files = [p]
        found += [f.resolve() for f in files]
    return list(dict.fromkeys(found))


def input_hash(path: str | Path) -> str:
    """sha256 of the file's bytes and of its seam label sidecar's, if it has one."""
    from core.seams.labels import sidecar_path

    h = hashlib.sha256()
    sidecar = sidecar_path(path)
    for part in [Path(path)] + ([sidecar] if sidecar.is_file() else []):
        h.update(part.name.encode() + b"\0")
        with open(part, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                h.update(chunk)
    return h.hexdigest()


def settings_hash(model_dir: str | Path, settings: dict) -> str:
    """sha256 of the model folder's files (``model.json``, ``weights.pt``) and ``settings`` (JSON-plain)."""
    h = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for f in sorted(Path(model_dir).iterdir()):
        if f.is_file() and not f.name.startswith("."):
            h.update(f.name.encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def safe_stem(path: Path) -> str:
    """The file's stem with anything but letters, digits, ``.``, ``-`` and ``_`` replaced by ``_``."""
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", path.stem).lstrip(".") or "asset"
    return stem[:100]


def unique_name(path: Path, taken: set[str]) -> str:
    """A name for ``path`` not in ``taken``: its stem, else its stem and a hash of its path."""
    stem = safe_stem(path)
    if stem not in taken:
        return stem
    digest = hashlib.sha1(str(path).encode()).hexdigest()
    for n in range(6, 41):
        name = f"{stem}-{digest[:n]}"
        if name not in taken:
            return name
    raise GraphSeamError(f"{path}: cannot find a unique output name")  # pragma: no cover (sha1 collisions)


@dataclass(frozen=True)
class Layout:
    """Where a batch in ``root`` writes (the module docstring's layout)."""

    root: Path
    fmt: str = "obj"

    @property
    def manifest(self) -> Path:
        return self.root / MANIFEST_FILE

    def outputs(self, name: str) -> dict[str, str]:
        """The asset's files, relative to the root: ``map``, ``report``, ``thumbnail``."""
        return {"map": f"maps/{name}.{self.fmt}", "report": f"reports/{name}.json", "thumbnail": f"thumbs/{name}.png"}

    def prepare(self) -> None:
        """Create the folders and remove temporary files a killed run may have left (the hidden ``.NAME.*``
        files of ``core.io.atomic`` in the batch's own folders and for its own files)."""
        if self.root.exists() and not self.root.is_dir():
            raise GraphSeamError(f"{self.root}: exists and is not a folder")
        for sub in SUBFOLDERS:
            folder = self.root / sub
            folder.mkdir(parents=True, exist_ok=True)
            for f in folder.iterdir():
                if f.name.startswith(".") and f.is_file():
                    f.unlink()
        for own in SUMMARY_FILES:
            for f in self.root.glob(f".{own}.*"):
                f.unlink()


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_file(path: Path, data: bytes | str) -> None:
    """Write ``path`` atomically (``core.io.atomic``) with the permissions a plain ``open`` would give it (the
    temporary file of an atomic write is private to its owner, and a batch's outputs are for the studio)."""
    from core.io.atomic import atomic_write_bytes

    atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)
    os.chmod(path, _default_mode())


def partial_files(root: Path) -> list[Path]:
    """Hidden temporary files under ``root`` (what an interrupted atomic write leaves); none after a batch."""
    return sorted(p for p in Path(root).rglob(".*") if p.is_file())
