"""The one composition of GraphSeam's stages: a mesh and a seam source in, a UV map, its files and its report out.

    load          core.io.load_mesh                      (the caller's: CLI, app, batch, Blender)
    predict       core.learn.predict      features -> dual graph -> network -> probabilities (E,)
    post-process  core.seams.postprocess  threshold -> skeleton -> merge -> Steiner tree -> seam ends
    unwrap        core.uv.unwrap          cut -> flatten (LSCM, SLIM) -> pack -> distortion
    export        core.uv.export          OBJ / glTF / GLB, and the report JSON (:func:`write_outputs`)

The CLI (``graphseam unwrap``), the app's worker processes and the bench scripts call :func:`run` (or
:func:`seams_from_probabilities` for the seams alone); nothing else sequences the stages. Every stage reports
progress (``core.progress``) and checks the cancel token between stages, so a caller shows a bar or stops a run
the same way everywhere. torch is imported only for a model with a torch network (the shipped models predict
with numpy: ``core.learn.infer``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GraphSeamError
from core.io.atomic import atomic_write_json
from core.mesh import Mesh
from core.progress import CancelToken, ProgressCallback, report
from core.seams.postprocess import PostprocessParams, postprocess_steps
from core.uv.unwrap import UnwrapOptions, UnwrapResult, unwrap
from core.versioned import json_ready

STAGES = ("predict", "postprocess", "unwrap", "export")


@dataclass(frozen=True)
class PipelineResult:
    """What :func:`run` produced.

    Attributes:
        mesh: the input mesh.
        probabilities: ``(E,)`` float seam probabilities (from the model or given), None for a seam source.
        stages: seams ``(E,)`` bool after each post-processing stage (empty for a seam source).
        seams: ``(E,)`` bool the seams the map was cut along (before the cuts ``unwrap`` adds).
        unwrap: the :class:`~core.uv.unwrap.UnwrapResult` (None when run with ``unwrap=False``).
        params: the post-processing settings used (None for a seam source).
        seconds: wall time of each stage and sub-stage.
        familiarity: how like its training meshes the model found this mesh
            (:class:`~core.learn.familiarity.Assessment`), None without a model or when it carries no reference.
    """

    mesh: Mesh
    probabilities: np.ndarray | None
    stages: dict
    seams: np.ndarray
    unwrap: UnwrapResult | None
    params: PostprocessParams | None
    seconds: dict = field(default_factory=dict)
    familiarity: object = None

    def report(self, labels: np.ndarray | None = None) -> dict:
        """Every figure of the map, JSON-ready (non-finite numbers are None): the unwrap's report with the
        pipeline's stage timings first, the post-processing settings when there were probabilities, and with
        ``labels`` ``(E,)`` bool the seams' rates against them (``against_labels``: TPR, FPR, precision, F1...,
        ``core.learn.metrics``). The CLI and the app write exactly this."""
        figures = dict(self.unwrap.report) if self.unwrap is not None else {}
        figures["seams"] = int(self.seams.sum())
        figures["seconds"] = {**{k: round(v, 6) for k, v in self.seconds.items()}, **figures.get("seconds", {})}
        if self.params is not None:
            figures["postprocess"] = self.params.to_dict()
        if self.familiarity is not None:
            figures["familiarity"] = self.familiarity.summary()
        if labels is not None:
            from core.learn.metrics import confusion, rates

            figures["against_labels"] = dict(rates(confusion(np.asarray(labels, dtype=bool), self.seams)))
        return json_ready(figures)


def _check_cancel(cancel: CancelToken | None) -> None:
    if cancel is not None:
        cancel.raise_if_cancelled()


def seams_from_probabilities(mesh: Mesh, probabilities, params: PostprocessParams = PostprocessParams(), *,
                             every_stage: bool = False, progress: ProgressCallback | None = None,
                             cancel: CancelToken | None = None, seconds: dict | None = None) -> dict:
    """The post-processing stage: seams after each step (``core.seams.postprocess.postprocess_steps``) by name,
    ``"ends"`` being the final seams; progress per step and a cancel check between steps."""
    out: dict[str, np.ndarray] = {}
    timings = {} if seconds is None else seconds
    t = time.perf_counter()
    for i, (step, seams) in enumerate(postprocess_steps(mesh, probabilities, params, every_stage=every_stage)):
        out[step] = seams
        timings[step] = time.perf_counter() - t
        report(progress, "postprocess", i + 1, None, step)
        _check_cancel(cancel)
        t = time.perf_counter()
    return out


def run(mesh: Mesh, *, model=None, probabilities=None, seams=None,
        params: PostprocessParams = PostprocessParams(), options: UnwrapOptions = UnwrapOptions(),
        orders: int = 1, every_stage: bool = False, unwrap_map: bool = True,
        progress: ProgressCallback | None = None, cancel: CancelToken | None = None) -> PipelineResult:
    """Mesh to UV map. Exactly one seam source: ``model`` (predict, then post-process), ``probabilities``
    ``(E,)`` (post-process) or ``seams`` ``(E,)`` bool (used as they are). ``unwrap_map=False`` stops after the
    seams. Raises :class:`~core.progress.Cancelled` when ``cancel`` is set between stages."""
    given = [name for name, v in (("model", model), ("probabilities", probabilities), ("seams", seams))
             if v is not None]
    if len(given) != 1:
        raise GraphSeamError(f"the pipeline needs exactly one seam source (model, probabilities or seams), "
                             f"got {', '.join(given) or 'none'}")
    seconds: dict[str, float] = {}
    stages: dict[str, np.ndarray] = {}
    familiarity = None
    if model is not None:
        from core.learn.familiarity import predict_and_assess  # torch only for a model with a torch network

        report(progress, "predict", 0, 1)
        probabilities, familiarity = predict_and_assess(mesh, model, params.threshold, orders, seconds)
        report(progress, "predict", 1, 1)
        _check_cancel(cancel)
    if probabilities is not None:
        stages = seams_from_probabilities(mesh, probabilities, params, every_stage=every_stage, progress=progress,
                                          cancel=cancel, seconds=seconds)
        seams = stages["ends"]
    seams = np.asarray(seams, dtype=bool)
    result = None
    if unwrap_map:
        report(progress, "unwrap", 0, 1)
        result = unwrap(mesh, seams, options)
        report(progress, "unwrap", 1, 1)
    return PipelineResult(mesh=mesh, probabilities=probabilities, stages=stages, seams=seams, unwrap=result,
                          params=params if probabilities is not None else None, seconds=seconds,
                          familiarity=familiarity)


def live_steps(mesh: Mesh, *, probabilities=None, seams=None, params: PostprocessParams = PostprocessParams(),
               options: UnwrapOptions = UnwrapOptions(quality="preview")):
    """:func:`run` for a live view, as a generator: ``("seams", seams, final)`` first for the seams before the
    Steiner tree (shown at once; only when DST runs), then for the final seams, then ``("unwrap", UnwrapResult)``
    of the final seams. The final seams are exactly :func:`run`'s."""
    if probabilities is not None:
        for step, found in postprocess_steps(mesh, probabilities, params, preview=True):
            if step in ("preview", "ends"):
                yield "seams", found, step == "ends"
        seams = found
    else:
        seams = np.asarray(seams, dtype=bool)
        yield "seams", seams, True
    yield "unwrap", unwrap(mesh, seams, options)


def own_labels(mesh: Mesh) -> np.ndarray | None:
    """The mesh's own seam labels (its label sidecar, else its UV seams; ``core.seams.labels.labels_for``), or
    None: what a report's ``against_labels`` compares with."""
    from core.seams.labels import labels_for

    found = labels_for(mesh)
    return None if found is None else np.asarray(found, dtype=bool)


def write_report(path: str | Path, figures: dict) -> None:
    """Write a report (or any dict of figures) as JSON, atomically; non-finite numbers become null."""
    atomic_write_json(path, json_ready(figures))


def write_outputs(mesh: Mesh, result: UnwrapResult, out: str | Path | None = None,
                  report_path: str | Path | None = None, figures: dict | None = None,
                  triangulate: bool = False) -> None:
    """The export stage: the UV map to ``out`` (format by suffix; an OBJ keeps the input's polygons unless
    ``triangulate``) and ``figures`` to ``report_path``, both or neither (``core.io.atomic.write_together``). The
    export path is checked before anything is written."""
    from core.io.atomic import write_together
    from core.uv.export import check_export_path, export_uv_map

    if out is not None:
        check_export_path(out)
    with write_together():
        if out is not None:
            export_uv_map(out, mesh, result, triangulate=triangulate)
        if report_path is not None:
            write_report(report_path, figures if figures is not None else json_ready(result.report))
