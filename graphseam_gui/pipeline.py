"""The one place where the app calls the GraphSeam core pipeline.

Every heavy step the app runs (load, predict, postprocess, unwrap, export, train, metrics) is a core function
called from here, so the widgets never reach into the core and the app re-implements none of the pipeline.
Functions are plain (no Qt) so that the worker processes and tests can call them directly; the ``*_job`` functions
are what the worker processes run (``fn(emit, *args)``, see ``graphseam_gui.process_server``). torch is imported
only by the functions that need a model, so the refine and export processes never load it (370 -> 90 MB).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from core import pipeline as core_pipeline
from core.data import demo
from core.errors import GraphSeamError, ModelError
from core.io import load_mesh as core_load_mesh
from core.learn import metrics, recipes
from core.learn.config import TrainConfig
from core.mesh import Mesh, shell_labels
from core.resources import bundled_model_dir
from core.seams import labels
from core.seams import postprocess as core_postprocess
from core.seams import tuning as pp_tuning
from core.uv.unwrap import UnwrapOptions

DEFAULT_MODEL_DIR = bundled_model_dir()
_PP_DEFAULTS = core_postprocess.PostprocessParams()


@dataclass(frozen=True)
class SeamSettings:
    """What the app's controls set (defaults: the core's ``PostprocessParams``); ``quality`` is the unwrap
    quality of the live UV view (exports always use ``"final"``). ``base``: the post-processing fields no control
    sets (e.g. whether DST may re-route seams): the model's tuned settings (``core.seams.tuning``) or the defaults."""

    threshold: float = _PP_DEFAULTS.threshold
    skeleton_distance: int = _PP_DEFAULTS.skeleton_distance
    min_shell_faces: int = _PP_DEFAULTS.min_shell_faces
    dst: bool = _PP_DEFAULTS.dst
    seam_ends: bool = _PP_DEFAULTS.seam_ends
    quality: str = "preview"
    base: core_postprocess.PostprocessParams = _PP_DEFAULTS

    def postprocess_params(self) -> core_postprocess.PostprocessParams:
        return replace(self.base.with_seam_ends(self.seam_ends), threshold=float(self.threshold),
                       skeleton_distance=int(self.skeleton_distance), min_shell_faces=int(self.min_shell_faces),
                       dst=bool(self.dst))


def default_settings() -> SeamSettings:
    """The settings a new document starts with."""
    return SeamSettings()


def model_settings(model) -> dict | None:
    """The :class:`SeamSettings` fields a model's tuned post-processing settings set (``core.seams.tuning``, written
    by ``graphseam tune``), for ``Document.set_settings``; None when the model carries none (the bundled default
    model): then the controls stay where the artist left them."""
    carried = pp_tuning.carried_params(model)
    if carried is None:
        return None
    return {"threshold": carried.threshold, "skeleton_distance": carried.skeleton_distance,
            "min_shell_faces": carried.min_shell_faces, "dst": carried.dst,
            "seam_ends": carried.seam_ends, "base": carried}


# --- loading ---------------------------------------------------------------------------------------------------

def load_mesh(path: str | Path) -> Mesh:
    """Any mesh file the core reads (OBJ, PLY, glTF, GLB); raises :class:`~core.errors.MeshError`."""
    return core_load_mesh(path)


def open_job(emit, path: str) -> tuple[Mesh, np.ndarray | None]:
    """Open a mesh file for the app (run in the worker process): the mesh and its initial labels. Any failure is
    a :class:`~core.errors.GraphSeamError` whose message names the file."""
    try:
        mesh = load_mesh(path)
        return mesh, initial_labels(mesh)
    except GraphSeamError:
        raise
    except Exception as exc:  # a reader bug must not read as a crash; say which file and what happened
        raise GraphSeamError(f"{path}: could not be opened ({type(exc).__name__}: {exc})") from exc


def demo_mesh(seed: int = 0) -> Mesh:
    """The built-in demo character, labelled by construction (``mesh.uv_seams``)."""
    return demo.demo_character(seed)


def initial_labels(mesh: Mesh, sidecar: str | Path | None = None) -> np.ndarray | None:
    """Seam labels of a freshly opened mesh (``core.seams.labels.labels_for``): its sidecar, else its UV seams, else
    None."""
    found = labels.labels_for(mesh, sidecar)
    return None if found is None else np.asarray(found, dtype=bool)


# --- models and prediction -------------------------------------------------------------------------------------

def load_model(model_dir: str | Path):
    """The model in ``model_dir`` (a checkpoint folder); raises :class:`~core.errors.ModelError`."""
    model_dir = Path(model_dir)
    if not model_dir.is_dir():
        raise ModelError(f"{model_dir}: model folder not found")
    from core.learn import checkpoint  # torch: imported only where a model is used (the refine/export processes never

    return checkpoint.load_model(model_dir)


def default_model_dir() -> Path | None:
    return DEFAULT_MODEL_DIR if DEFAULT_MODEL_DIR.is_dir() else None


def _timed(fn, *args):
    """``(fn(*args), seconds it took)``: what the jobs hand back, so the stats panel can show where time goes."""
    start = time.perf_counter()
    value = fn(*args)
    return value, time.perf_counter() - start


def predict_with_insight(mesh: Mesh, model) -> tuple[np.ndarray, tuple | None]:
    """Probabilities ``(E,)`` float32 and, when the model carries a familiarity reference, ``(Assessment,
    [Region])`` (``core.learn.familiarity``: how like the style set the mesh is, and where a correction would teach
    the model most), from one forward pass; else None. Uncertainty is measured at the model's tuned threshold."""
    from core.learn import familiarity

    probabilities, found = familiarity.predict_and_assess(mesh, model, pp_tuning.params_for(model).threshold)
    probabilities = np.asarray(probabilities, dtype=np.float32)
    if probabilities.shape != (mesh.n_edges,):
        raise GraphSeamError(f"the model returned {probabilities.shape} probabilities for {mesh.n_edges} edges")
    return probabilities, None if found is None else (found, familiarity.teaching_regions(mesh, found))


def predict_job(emit, mesh: Mesh, model) -> tuple[np.ndarray, float, tuple | None]:
    """The app's prediction (run in the worker process): probabilities, the seconds they took, and the
    familiarity insight of :func:`predict_with_insight`."""
    (probabilities, insight), seconds = _timed(predict_with_insight, mesh, model)
    return probabilities, seconds, insight


# --- post-processing and unwrapping (core.pipeline) -------------------------------------------------------

def postprocess(mesh: Mesh, probabilities: np.ndarray, settings: SeamSettings) -> np.ndarray:
    """Seams ``(E,)`` bool from probabilities, exactly as ``core.pipeline.run`` gives them."""
    found = core_pipeline.run(mesh, probabilities=probabilities, params=settings.postprocess_params(),
                              unwrap_map=False)
    return np.asarray(found.seams, dtype=bool)


def update_job(emit, mesh: Mesh, source: tuple, settings: SeamSettings) -> None:
    """What the app recomputes after a settings change (run in the worker process), through
    ``core.pipeline.live_steps``.

    ``source`` is ``("prediction", probabilities)``, ``("labels", labels)`` or ``("none", None)``. Emits
    ``("seams", (seams, shells(mesh, seams), final, seconds))``: for a prediction first the seams before DST
    (shown at once), then the final ones; then ``("unwrap", (UnwrapResult, seconds))`` for the final seams.
    """
    start = time.perf_counter()
    kind, values = source
    given = ({"probabilities": values} if kind == "prediction" else
             {"seams": values if kind == "labels" else np.zeros(mesh.n_edges, dtype=bool)})
    t = start
    for step in core_pipeline.live_steps(mesh, **given, params=settings.postprocess_params(),
                                         options=UnwrapOptions(quality=settings.quality)):
        if step[0] == "seams":
            _, seams, final = step
            emit("seams", (np.asarray(seams, dtype=bool), shells(mesh, seams), final, time.perf_counter() - start))
            t = time.perf_counter()
        else:
            emit("unwrap", (step[1], time.perf_counter() - t))


def refine_job(emit, mesh: Mesh, seams: np.ndarray):
    """The refined map of the live seams (run in the refine process): ``(UnwrapResult, seconds)``, final quality,
    what an export writes."""
    return _timed(unwrap, mesh, seams, "final")


def unwrap(mesh: Mesh, seams: np.ndarray, quality: str = "preview"):
    """The pipeline's map of ``seams``: corner_uvs (F,3,2), shell_of_face, face_ratio, flipped, report."""
    return core_pipeline.run(mesh, seams=seams, options=UnwrapOptions(quality=quality)).unwrap


def export_job(emit, mesh: Mesh, seams: np.ndarray, path: str) -> dict:
    """File > Export UV map (run in the export process): the final-quality unwrap of ``seams``, written
    atomically to ``path``; returns the report."""
    result = core_pipeline.run(mesh, seams=seams, options=UnwrapOptions(quality="final"))
    _write(path, core_pipeline.write_outputs, mesh, result.unwrap, path)
    return result.report()


def report_job(emit, mesh: Mesh, source: tuple, settings: SeamSettings, path: str,
               labels: np.ndarray | None = None, familiarity=None) -> dict:
    """File > Export report (run in the export process): ``core.pipeline``'s report of the final-quality map,
    written atomically to ``path`` as JSON, exactly what ``graphseam unwrap --report`` writes for the same mesh,
    seams and settings. ``source`` is ``("prediction", probabilities)`` (post-processed with ``settings``) or
    ``("labels", seams)``; with ``labels`` the report holds the seams' rates against them, with ``familiarity``
    (the prediction's :class:`~core.learn.familiarity.Assessment`) its summary, as ``graphseam unwrap --model``
    writes it."""
    kind, values = source
    given = {"probabilities": values} if kind == "prediction" else {"seams": values}
    result = core_pipeline.run(mesh, **given, params=settings.postprocess_params(),
                               options=UnwrapOptions(quality="final"))
    figures = result.report(labels=labels)
    if familiarity is not None and kind == "prediction":
        figures["familiarity"] = familiarity.summary()
    _write(path, core_pipeline.write_report, path, figures)
    return figures


def _write(path: str, fn, *args) -> None:
    """Run the writer ``fn(*args)``; a file system error becomes a GraphSeamError naming ``path``."""
    try:
        fn(*args)
    except OSError as exc:
        raise GraphSeamError(f"{path}: {exc.strerror or exc}") from exc


def shells(mesh: Mesh, seams: np.ndarray) -> tuple[int, np.ndarray]:
    """``(count, (F,) shell id)`` after cutting along ``seams``."""
    return shell_labels(mesh, seams)


# --- metrics ---------------------------------------------------------------------------------------------------

def seam_metrics(seams: np.ndarray, truth: np.ndarray) -> dict:
    """``core.learn.metrics.rates`` (TPR, FPR, F1, ...) of ``seams`` against the labels ``truth``."""
    return dict(metrics.rates(metrics.confusion(truth, seams)))


# --- training --------------------------------------------------------------------------------------------------

def retrain_config(**overrides) -> TrainConfig:
    """The one-click retrain's settings without an active model (``core.learn.recipes.retrain_for``), with
    ``overrides`` on top: what the window checks the overrides against before the trainer process starts."""
    return recipes.retrain_for(None, **overrides)


def retrain_job(emit, style_root: str, overrides: dict, cancel, model_dir: str, init_dir: str | None = None) -> tuple:
    """The one-click retrain (run in the trainer process): ``core.learn.retrain.retrain_style_set`` from the model
    in ``init_dir`` (the active one; None: the fast network from scratch) with ``overrides``, on every mesh of the
    style set at ``style_root``, emitting ``("progress", ProgressEvent)`` per epoch, and save the model to
    ``model_dir``.

    Returns ``("done", model_dir, model)`` with the model as loaded back from ``model_dir`` (so what becomes
    active is what was saved, and the window does not load it on its thread), or ``("cancelled", None, None)``;
    nothing is written unless training finished.
    """
    from core.data.style_set import StyleSet
    from core.learn.checkpoint import load_model as load_torch_model
    from core.learn.retrain import retrain_style_set, save_retrained

    initial = load_torch_model(init_dir) if init_dir else None
    result, train_set, val_set = retrain_style_set(StyleSet(style_root).training_pairs(), initial,
                                                   progress=lambda event: emit("progress", event), cancel=cancel,
                                                   **overrides)
    if result.cancelled or cancel.cancelled:
        return "cancelled", None, None
    save_retrained(model_dir, result, train_set, val_set, init_dir)
    return "done", model_dir, load_model(model_dir)


