"""The one place where the app calls the GraphSeam core pipeline.

Every heavy step the app runs (load, predict, postprocess, unwrap, export, train, metrics) goes through a function
here, so the widgets never import core modules that do work and the app re-implements none of the pipeline.
Functions are plain (no Qt) so that worker threads and tests can call them directly.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import GraphSeamError, ModelError
from core.mesh import Mesh, shell_labels

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MODEL_DIR = ROOT / "resources" / "models" / "default"


class PipelineUnavailable(GraphSeamError):
    """A core stage the app needs is not installed in this GraphSeam."""


def _core(module: str):
    try:
        return importlib.import_module(f"core.{module}")
    except ModuleNotFoundError as exc:
        if exc.name == f"core.{module}":
            raise PipelineUnavailable(f"this GraphSeam has no core.{module} (the {module} stage is missing)") from None
        raise


@dataclass(frozen=True)
class SeamSettings:
    """What the app's controls set. ``quality`` is the unwrap quality used for the live UV view."""

    threshold: float = 0.5
    skeleton_distance: int = 2
    min_shell_faces: int = 20
    dst: bool = True
    quality: str = "preview"


# --- loading ---------------------------------------------------------------------------------------------------

def load_mesh(path: str | Path) -> Mesh:
    """Any mesh file the core reads (OBJ, PLY, glTF, GLB); raises :class:`~core.errors.MeshError`."""
    from core.io import load_mesh as core_load_mesh

    return core_load_mesh(path)


def demo_mesh(seed: int = 0) -> Mesh:
    """The built-in demo character, labelled by construction (``mesh.uv_seams``)."""
    return _core("demo").demo_character(seed)


def initial_labels(mesh: Mesh, sidecar: str | Path | None = None) -> np.ndarray | None:
    """Seam labels of a freshly opened mesh: its label sidecar when there is one, else its UV seams, else None."""
    try:
        labels_mod = _core("labels")
    except PipelineUnavailable:
        labels_mod = None
    if labels_mod is not None:
        labels = labels_mod.labels_for(mesh, sidecar)
        return None if labels is None else np.asarray(labels, dtype=bool)
    return mesh.uv_seams.copy() if mesh.has_uvs else None


# --- models and prediction -------------------------------------------------------------------------------------

def load_model(model_dir: str | Path):
    """The model in ``model_dir`` (a checkpoint folder); raises :class:`~core.errors.ModelError`."""
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise ModelError(f"{model_dir}: model folder not found")
    return _core("checkpoint").load_model(model_dir)


def default_model_dir() -> Path | None:
    return DEFAULT_MODEL_DIR if DEFAULT_MODEL_DIR.is_dir() else None


def predict(mesh: Mesh, model) -> np.ndarray:
    """Seam probabilities ``(E,)`` float32 over ``mesh.edges``."""
    probabilities = np.asarray(_core("predict").predict(mesh, model), dtype=np.float32)
    if probabilities.shape != (mesh.n_edges,):
        raise GraphSeamError(f"the model returned {probabilities.shape} probabilities for {mesh.n_edges} edges")
    return probabilities


# --- post-processing and unwrapping ----------------------------------------------------------------------------

def postprocess(mesh: Mesh, probabilities: np.ndarray, settings: SeamSettings) -> np.ndarray:
    """Seams ``(E,)`` bool from probabilities, exactly as ``core.postprocess.postprocess`` gives them."""
    pp = _core("postprocess")
    params = pp.PostprocessParams(threshold=float(settings.threshold),
                                  skeleton_distance=int(settings.skeleton_distance),
                                  min_shell_faces=int(settings.min_shell_faces), dst=bool(settings.dst))
    return np.asarray(pp.postprocess(mesh, probabilities, params), dtype=bool)


def unwrap(mesh: Mesh, seams: np.ndarray, quality: str = "preview"):
    """``core.unwrap.unwrap`` result (corner_uvs, shell_of_face, face_ratio, flipped, report)."""
    uw = _core("unwrap")
    return uw.unwrap(mesh, seams, uw.UnwrapOptions(quality=quality))


def export_uv_map(path: str | Path, mesh: Mesh, result) -> None:
    """Write the UV map (OBJ or glTF/GLB by suffix) through the core exporter."""
    _core("export").export_uv_map(path, mesh, result)


def write_report(path: str | Path, report: dict) -> None:
    from core.io.atomic import atomic_write_json

    atomic_write_json(path, _plain(report))


def _plain(obj):
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def shells(mesh: Mesh, seams: np.ndarray) -> tuple[int, np.ndarray]:
    return shell_labels(mesh, seams)


# --- metrics ---------------------------------------------------------------------------------------------------

def seam_metrics(mesh: Mesh, seams: np.ndarray, labels: np.ndarray) -> dict:
    """TPR, FPR, F1 (and the rest of ``core.metrics.rates``) of ``seams`` against ``labels``."""
    m = _core("metrics")
    return dict(m.rates(m.confusion(labels, seams)))


def model_summary(model) -> dict:
    """What the model panel shows: architecture and the checkpoint's metadata (best epoch figures)."""
    meta = dict(getattr(model, "metadata", {}) or {})
    config = getattr(model, "config", None)
    return {"arch": getattr(config, "arch", "?"), **meta}


# --- training --------------------------------------------------------------------------------------------------

RETRAIN_DEFAULTS = {"max_epochs": 60, "patience": 15, "max_seconds": 120.0}
"""The one-click retrain: the core's fast default model, bounded so that a retrain takes about two minutes."""


def retrain_config(**overrides):
    """``core.config.TrainConfig`` for the app's one-click retrain, with ``overrides``."""
    return _core("config").TrainConfig(**{**RETRAIN_DEFAULTS, **overrides})


def train(train_set, val_set, config, progress=None, cancel=None):
    """``core.training.train``: returns its ``TrainResult`` (``result.cancelled`` set when cancelled)."""
    return _core("training").train(train_set, val_set, config, progress=progress, cancel=cancel)


def save_model(model_dir: str | Path, model, extra_metadata: dict | None = None) -> Path:
    return _core("checkpoint").save_model(model_dir, model, extra_metadata)


# --- TEMPORARY stand-ins, used only while a core stage has not landed; delete each once its module exists -------

class _Interim:
    """Minimal stand-ins so the app can be developed before the core stages land (never used once they exist)."""

    class postprocess:
        @dataclass(frozen=True)
        class PostprocessParams:
            threshold: float = 0.5
            skeleton_distance: int = 2
            min_shell_faces: int = 20
            dst: bool = True

        @staticmethod
        def postprocess(mesh, probabilities, params):
            return (np.asarray(probabilities) >= params.threshold) & mesh.topology.interior

    class unwrap:
        @dataclass(frozen=True)
        class UnwrapOptions:
            quality: str = "preview"

        @dataclass(frozen=True)
        class UnwrapResult:
            corner_uvs: np.ndarray
            shell_of_face: np.ndarray
            face_ratio: np.ndarray
            flipped: np.ndarray
            report: dict

        @classmethod
        def unwrap(cls, mesh, seams, options):
            n, shell = shell_labels(mesh, seams)
            corner = np.zeros((mesh.n_faces, 3, 2))
            side = int(np.ceil(np.sqrt(n)))
            for s in range(n):
                fs = np.flatnonzero(shell == s)
                p = mesh.vertices[mesh.faces[fs]].reshape(-1, 3)
                c = p - p.mean(0)
                _, _, vt = np.linalg.svd(c, full_matrices=False)
                uv = c @ vt[:2].T
                uv = (uv - uv.min(0)) / max(np.ptp(uv, axis=0).max(), 1e-12)
                corner[fs] = (uv * 0.9 / side + [s % side / side, s // side / side]).reshape(-1, 3, 2)
            a = mesh.face_areas
            d = corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0]
            uva = 0.5 * (d[0][:, 0] * d[1][:, 1] - d[0][:, 1] * d[1][:, 0])
            ratio = np.ones(mesh.n_faces)
            for s in range(n):
                m = shell == s
                ratio[m] = np.abs(uva[m]) / max(np.abs(uva[m]).sum(), 1e-12) * a[m].sum() / np.maximum(a[m], 1e-12)
            flipped = uva <= 0
            for s in range(n):
                m = shell == s
                if flipped[m].mean() > 0.5:
                    flipped[m] = ~flipped[m]
            report = {"shells": n, "flips": int(flipped.sum()),
                      "seam_length": float(mesh.edge_lengths[seams].sum() / np.sqrt(a.sum() / np.pi)),
                      "area_distortion": float((a * np.abs(1 - ratio)).sum() / a.sum())}
            return cls.UnwrapResult(corner, shell, ratio, flipped, report)

    class export:
        @staticmethod
        def export_uv_map(path, mesh, result):
            from core.io.obj import write_obj
            write_obj(path, mesh, corner_uvs=result.corner_uvs)



_real_core = _core


def _core(module: str):  # noqa: F811  (TEMPORARY: falls back to the stand-ins above)
    try:
        return _real_core(module)
    except PipelineUnavailable:
        stand_in = getattr(_Interim, module, None)
        if stand_in is None:
            raise
        return stand_in
