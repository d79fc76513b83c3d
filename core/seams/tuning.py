"""Post-processing settings chosen for a model on labelled meshes, and the settings a model carries.

The best skeleton distance depends on the model: a model with wide, blurry seam bands needs thinning (distance 3),
a sharp one loses true seam edges to it (distance 0 is right; docs/postprocess.md). :func:`tune` runs a small grid
of :class:`~core.seams.postprocess.PostprocessParams` (threshold x skeleton distance x seam-ends stage on/off x DST
keeping or re-routing the seams) over labelled meshes, unwraps every result the way the experiments do
(``quality="final"``, not packed), and among the settings whose mean shell count is within ``shell_tolerance`` of
the labels' and that leave no more shells below the minimum size than the labels do, picks the one within the
tolerance on the most meshes, then the lowest mean area distortion: the issue's post-processing targets (the
artist's shell count on every file), measured on meshes the user holds out.

The chosen settings travel with the model (:func:`carry`, in its metadata under ``"postprocess"``) so that
``graphseam unwrap --model`` and the app start from them; :func:`carried_params` reads them back (``None`` for a
model without them, e.g. the bundled default, which then uses the core defaults).

Grid keys are ``"threshold/distance/dst mode/ends mode"`` (e.g. ``"0.5/0/replace/off"``), the keys of
``bench/exp_pp_sweep.py``'s result files.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from core.errors import GraphSeamError
from core.mesh import shell_labels
from core.seams.postprocess import PostprocessParams, postprocess
from core.progress import report
from core.uv.unwrap import UnwrapOptions, unwrap

METADATA_KEY = "postprocess"
DST_MODES = {"keep": True, "replace": False}  # key word -> PostprocessParams.dst_keep_seams
ENDS_MODES = {"on": True, "off": False}  # key word -> PostprocessParams.seam_ends
THRESHOLDS = (0.3, 0.5, 0.7)
DISTANCES = (0, 2, 3)
FIGURE_OPTIONS = UnwrapOptions(quality="final", pack=False)
"""How the figures are measured: SLIM-refined, not packed (the figures are per-shell scaled, so packing does not
change them)."""


def grid_params(threshold: float, distance: int, dst_mode: str, ends_mode: str,
                base: PostprocessParams = PostprocessParams()) -> PostprocessParams:
    """The parameters of one grid point; the fields the grid does not vary come from ``base``."""
    if dst_mode not in DST_MODES or ends_mode not in ENDS_MODES:
        raise GraphSeamError(f"unknown grid point {dst_mode!r}/{ends_mode!r}: DST mode is one of "
                             f"{', '.join(DST_MODES)}, seam ends one of {', '.join(ENDS_MODES)}")
    return replace(base.with_seam_ends(ENDS_MODES[ends_mode]), threshold=float(threshold),
                   skeleton_distance=int(distance), dst_keep_seams=DST_MODES[dst_mode])


def grid_key(params: PostprocessParams) -> str:
    """The grid key of ``params`` (``"t/d/mode/ends"``)."""
    mode = "keep" if params.dst_keep_seams else "replace"
    ends = "on" if params.seam_ends else "off"
    return f"{params.threshold}/{params.skeleton_distance}/{mode}/{ends}"


def params_from_key(key: str, base: PostprocessParams = PostprocessParams()) -> PostprocessParams:
    """Inverse of :func:`grid_key`. Keys of older sweeps lack the DST mode (then: keep) and the seam-ends mode
    (then: off)."""
    t, d, *rest = key.split("/")
    return grid_params(float(t), int(d), rest[0] if rest else "keep", rest[1] if len(rest) > 1 else "off", base)


def uv_figures(mesh, seams: np.ndarray, min_shell_faces: int, options: UnwrapOptions = FIGURE_OPTIONS) -> dict:
    """Area distortion, shells, smallest shell, shells below ``min_shell_faces``, flips, added cuts and seconds of
    ``core.uv.unwrap.unwrap(mesh, seams, options)``."""
    res = unwrap(mesh, seams, options)
    sizes = np.bincount(res.shell_of_face)
    return {"area_distortion": float(res.report["area_distortion"]), "shells": int(res.report["shells"]),
            "min_shell": int(sizes.min()), "small_shells": int((sizes < max(min_shell_faces, 1)).sum()),
            "flips": int(res.report["flips"]), "added_cuts": int(res.report["added_cut_edges"]),
            "seconds": float(res.report["seconds"]["total"])}


def mean_figures(rows: list[dict]) -> dict:
    """Mean of distortion and shell count, min of smallest shell, sums of small shells and flips over meshes."""
    return {"area_distortion": float(np.mean([r["area_distortion"] for r in rows])),
            "shells": float(np.mean([r["shells"] for r in rows])),
            "min_shell": int(min(r["min_shell"] for r in rows)),
            "small_shells": int(sum(r["small_shells"] for r in rows)),
            "flips": int(sum(r["flips"] for r in rows))}


def sweep(pairs, probabilities, thresholds=THRESHOLDS, distances=DISTANCES, dst_modes=tuple(DST_MODES),
          ends_modes=tuple(ENDS_MODES), base: PostprocessParams = PostprocessParams(),
          progress=None, shell_tolerance: float = 0.2) -> dict[str, dict]:
    """``{grid key: mean figures over the meshes}`` for every grid point, with ``meshes_within``: on how many
    meshes the shell count is within ``shell_tolerance`` of the labels' own shells. ``pairs``:
    ``[(Mesh, (E,) bool labels)]``; ``probabilities``: one ``(E,)`` array per mesh. ``progress`` (a ``core.progress`` callback) gets one ``"tune"`` event per grid point."""
    points = [(t, d, mode, ends) for t in thresholds for d in distances for ends in ends_modes for mode in dst_modes]
    artist = [shell_labels(m, np.asarray(s, dtype=bool))[0] for m, s in pairs]
    out = {}
    for i, point in enumerate(points):
        params = grid_params(*point, base=base)
        rows = [uv_figures(m, postprocess(m, p, params), params.for_mesh(m).min_shell_faces)
                for (m, _), p in zip(pairs, probabilities)]
        out[grid_key(params)] = {**mean_figures(rows), "meshes_within": int(sum(
            abs(r["shells"] - a) <= shell_tolerance * a for r, a in zip(rows, artist)))}
        report(progress, "tune", i + 1, len(points))
    return out


def labelled_figures(pairs, min_shell_faces: int | PostprocessParams = PostprocessParams().min_shell_faces) -> dict:
    """The labels' own seams through the same unwrap, averaged over the meshes: what :func:`choose` compares to.
    ``min_shell_faces``: the size below which a shell is small, or settings whose (scaled) size it is."""
    def size(mesh) -> int:
        if isinstance(min_shell_faces, PostprocessParams):
            return min_shell_faces.for_mesh(mesh).min_shell_faces
        return int(min_shell_faces)

    return mean_figures([uv_figures(m, s, size(m)) for m, s in pairs])


def choose(figures: dict[str, dict], labelled: dict, shell_tolerance: float = 0.2) -> str | None:
    """Among the grid keys whose mean shell count is within ``shell_tolerance`` (a fraction) of ``labelled``'s and
    that leave no more shells below the minimum than the labels themselves have (an artist's own islands, a
    fingernail, are not noise), the one within the tolerance on the most meshes (``meshes_within``: the target is
    every file), then with the lowest area distortion; None when none qualifies."""
    allowed = int(labelled.get("small_shells", 0))
    ok = {k: f for k, f in figures.items() if f["small_shells"] <= allowed
          and abs(f["shells"] - labelled["shells"]) <= shell_tolerance * labelled["shells"]}
    return min(ok, key=lambda k: (-ok[k].get("meshes_within", 0), ok[k]["area_distortion"])) if ok else None


@dataclass
class TuneResult:
    """What :func:`tune` found: ``params`` (None when no grid point qualifies), every grid point's ``figures``,
    the ``labelled`` figures they were compared with, and the ``meshes`` names."""

    params: PostprocessParams | None
    figures: dict[str, dict]
    labelled: dict
    meshes: list[str] = field(default_factory=list)

    def evidence(self) -> dict:
        """JSON facts stored beside the carried settings: the meshes, the chosen key's figures and the labels'."""
        key = None if self.params is None else grid_key(self.params)
        return {"meshes": self.meshes, "chosen": key, "figures": None if key is None else self.figures[key],
                "labelled": self.labelled, "grid_points": len(self.figures)}


def tune(pairs, probabilities, base: PostprocessParams = PostprocessParams(), shell_tolerance: float = 0.2,
         progress=None, **grid) -> TuneResult:
    """Choose post-processing settings on labelled meshes ``pairs`` (``[(Mesh, (E,) bool)]``) from a model's seam
    probabilities on them (one ``(E,)`` array per mesh, ``core.learn.predict.predict``): the sweep, the labels' figures
    and :func:`choose`. ``grid``: ``thresholds``, ``distances``, ``dst_modes``, ``ends_modes`` to narrow or widen
    the grid."""
    if not pairs:
        raise GraphSeamError("tuning post-processing needs at least one labelled mesh")
    if len(probabilities) != len(pairs):
        raise GraphSeamError(f"{len(probabilities)} probability arrays for {len(pairs)} meshes")
    for (mesh, seams), p in zip(pairs, probabilities):
        if not np.asarray(seams, dtype=bool).any():
            raise GraphSeamError(f"{mesh.name}: has no seam labels; tuning compares against labelled seams")
        if np.shape(p) != (mesh.n_edges,):
            raise GraphSeamError(f"{mesh.name}: {np.shape(p)} probabilities for {mesh.n_edges} edges")
    figures = sweep(pairs, probabilities, base=base, progress=progress, shell_tolerance=shell_tolerance, **grid)
    labelled = labelled_figures(pairs, base)
    key = choose(figures, labelled, shell_tolerance)
    return TuneResult(None if key is None else params_from_key(key, base), figures, labelled,
                      [m.name for m, _ in pairs])


def carry(model, params: PostprocessParams, evidence: dict | None = None) -> None:
    """Store ``params`` (and how they were chosen) in ``model.metadata`` so that they travel with the model when it
    is saved (``core.learn.checkpoint.save_model``)."""
    model.metadata[METADATA_KEY] = {"params": params.to_dict(), "evidence": dict(evidence or {})}


def carried_params(model) -> PostprocessParams | None:
    """The post-processing settings ``model`` carries (None when it carries none). A malformed entry raises
    :class:`GraphSeamError` (the model folder's loader names the folder)."""
    entry = (getattr(model, "metadata", None) or {}).get(METADATA_KEY)
    if entry is None:
        return None
    try:
        return PostprocessParams.from_dict(entry["params"])
    except (KeyError, TypeError) as exc:
        raise GraphSeamError(f"the model's post-processing settings are malformed ({exc})") from None


def params_for(model) -> PostprocessParams:
    """The settings post-processing starts from for ``model``: the carried ones, else the core defaults."""
    return carried_params(model) or PostprocessParams()


__all__ = ["DISTANCES", "DST_MODES", "ENDS_MODES", "METADATA_KEY", "THRESHOLDS", "TuneResult", "carried_params",
           "carry", "choose", "grid_key", "grid_params", "labelled_figures", "mean_figures", "params_for",
           "params_from_key", "sweep", "tune", "uv_figures"]
