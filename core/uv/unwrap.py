"""``unwrap(mesh, seams, options) -> UnwrapResult``: seams to a finished, packed UV map with its figures.

Stages: cut along the seams and add the fewest cuts that make each shell flattenable (``core.uv.cut``), flatten
(``core.uv.flatten``: LSCM, then SLIM for ``quality="final"``), measure (``core.uv.distortion``), pack
(``core.uv.pack``). The function is pure: the mesh and the seams are not modified.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from core.uv.cut import cut_mesh, effective_seams, make_discs, relief_cuts
from core.uv.distortion import FIGURES, distortion_report, seam_length
from core.errors import GraphSeamError, MeshError
from core.uv.flatten import flatten
from core.mesh import Mesh, check_edge_array
from core.uv.pack import PackOptions, pack, shelf_pack
from core.uv.shell_maps import METHOD_NAMES, carry_uv, folded_shells
from core.uv.slim import SLIM_ITERATIONS, SLIM_TOLERANCE, refine
from core.versioned import from_versioned_dict, to_versioned_dict

UNWRAP_SCHEMA_VERSION = 1
REPORT_KEYS = ("shells", "flips", "seam_length", "area_distortion", "log_area_distortion", "angle_distortion",
               "l2_stretch", "symmetric_dirichlet", "utilization", "added_cut_edges", "slim_iterations", "seconds")


SLIM_WORK = 2_500_000
"""Default ``UnwrapOptions.slim_work``: SLIM face-iterations per solve (the full 30 iterations up to ~83k faces,
2 at 1M)."""

RELIEF_ROUNDS = 4
"""At most this many rounds of relief cuts for shells that flatten only with folded faces."""

@dataclass(frozen=True)
class UnwrapOptions:
    """How to unwrap.

    Attributes:
        quality: ``"preview"`` (LSCM only, for live use) or ``"final"`` (LSCM then SLIM; no flipped faces).
        pack: pack the shells into the unit square (otherwise each shell stays centred on the origin, at
            UV area = 3D area).
        padding: gap between packed shells, in texels of a ``resolution``-texel atlas.
        resolution: atlas resolution used by the packer (sets the padding's size).
        texel_density: ``"uniform"``: every shell at the same scale (the only mode).
        slim_iterations, slim_tolerance: SLIM stops after this many iterations or when the symmetric Dirichlet
            energy falls by less than ``slim_tolerance`` (relative) in one iteration.
        rotate: turn shells to their minimum-area bounding box before packing (rotations only, never mirrors).
        slim_seconds: time limit for the SLIM iterations (None: none); the map stays flip-free whenever SLIM
            stops.
        slim_work: size-aware SLIM budget in face-iterations (None: none): a solve over F faces runs at most
            ``max(1, slim_work // F)`` iterations (``core.uv.slim.slim_cap``). The default leaves every mesh up to
            ``SLIM_WORK / slim_iterations`` (about 83k) faces its full ``slim_iterations``; a 1M-face mesh
            gets 2.
        packer: ``"xatlas"`` (tight), ``"shelf"`` (fast, for live previews) or ``"auto"`` (shelf for
            ``preview``, xatlas for ``final``).
    """

    quality: str = "final"
    pack: bool = True
    padding: int = 2
    resolution: int = 1024
    texel_density: str = "uniform"
    slim_iterations: int = SLIM_ITERATIONS
    slim_tolerance: float = SLIM_TOLERANCE
    rotate: bool = True
    packer: str = "auto"
    slim_seconds: float | None = None
    slim_work: int | None = SLIM_WORK

    def __post_init__(self):
        if self.quality not in ("preview", "final"):
            raise GraphSeamError(f"quality must be 'preview' or 'final', got {self.quality!r}")
        if self.texel_density != "uniform":
            raise GraphSeamError(f"texel_density must be 'uniform', got {self.texel_density!r}")
        if self.padding < 0 or self.resolution < 16:
            raise GraphSeamError("padding must be >= 0 and resolution >= 16")
        if self.packer not in ("auto", "xatlas", "shelf"):
            raise GraphSeamError(f"packer must be 'auto', 'xatlas' or 'shelf', got {self.packer!r}")
        if self.slim_iterations < 0:
            raise GraphSeamError("slim_iterations must be >= 0")
        if self.slim_work is not None and self.slim_work < 1:
            raise GraphSeamError("slim_work must be >= 1 or None")

    def to_dict(self) -> dict:
        return to_versioned_dict(self, UNWRAP_SCHEMA_VERSION)

    @classmethod
    def from_dict(cls, d: dict) -> "UnwrapOptions":
        return from_versioned_dict(cls, d, UNWRAP_SCHEMA_VERSION, "unwrap options")


@dataclass(frozen=True, eq=False)
class UnwrapResult:
    """A UV map and its figures.

    Attributes:
        corner_uvs: ``(F, 3, 2)`` UV per face corner, packed into the unit square (when ``options.pack``).
        shell_of_face: ``(F,)`` int64 shell id.
        face_ratio: ``(F,)`` r_f = a_f / A_f after per-shell scaling (the paper's D_f).
        flipped: ``(F,)`` bool flipped faces (see core.uv.distortion).
        added_cut_edges: ``(K,)`` int64 canonical edge ids cut to make shells flattenable.
        seams_used: ``(E,)`` bool edges that really cut the map: the input seams that open the surface plus
            the added cuts (a lone seam edge whose endpoints no other seam splits cuts nothing and is dropped).
        report: the figures (keys ``REPORT_KEYS`` plus ``global`` with the globally scaled figures).
        shell_figures: per shell, the figures and face count.
        shell_method: per shell, how it was flattened (``"lscm"``, ``"tutte"``, ``"slim"``).
    """

    corner_uvs: np.ndarray
    shell_of_face: np.ndarray
    face_ratio: np.ndarray
    flipped: np.ndarray
    added_cut_edges: np.ndarray
    seams_used: np.ndarray
    report: dict
    shell_figures: list = field(default_factory=list)
    shell_method: tuple = ()


def _check_mesh(mesh: Mesh) -> None:
    if mesh.n_faces == 0:
        raise MeshError(mesh.name, "the mesh has no faces to unwrap")
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(mesh.name, "vertex positions contain NaN or infinite values")


def _flatten_again(old_cut, cut, fr, shells: np.ndarray, quality: str, options: UnwrapOptions):
    """Flatten ``shells`` of ``cut``, a re-cut of ``old_cut`` whose extra seams lie inside those shells; every
    other shell keeps its map from ``fr`` (everything is solved again if the shells themselves changed)."""
    same = np.array_equal(cut.shell_of_face, old_cut.shell_of_face)
    keep = replace(fr, uv=carry_uv(old_cut, cut, fr.uv)) if same else None
    return flatten(cut, quality, options.slim_iterations, options.slim_tolerance, options.slim_seconds,
                   shells=shells if same else None, keep=keep, slim_work=options.slim_work)


def unwrap(mesh: Mesh, seams: np.ndarray, options: UnwrapOptions = UnwrapOptions()) -> UnwrapResult:
    """Cut ``mesh`` along ``seams`` ``(E,)`` bool (over the canonical edges), flatten, measure and pack.

    Seams on boundary or non-manifold edges are ignored (those edges separate faces anyway). Raises
    ``ValueError`` for a seam array of the wrong length and :class:`MeshError` for an empty or non-finite mesh.
    """
    _check_mesh(mesh)
    seams = check_edge_array(mesh, seams, "seams").astype(bool) & mesh.topology.interior
    seconds: dict[str, float] = {}
    t = time.perf_counter()
    cut_seams, added, cut = make_discs(mesh, seams)
    seconds["cut"] = time.perf_counter() - t
    fr = flatten(cut, options.quality, options.slim_iterations, options.slim_tolerance, options.slim_seconds,
                 slim_work=options.slim_work)
    if fr.needs_disc.any():
        # A shell with holes would not flatten without flips: cut it into a disc and flatten again.
        t = time.perf_counter()
        old_cut = cut
        cut_seams, more, cut = make_discs(mesh, cut_seams, shells=np.flatnonzero(fr.needs_disc),
                                          connect_boundaries=True)
        added = np.union1d(added, more)
        seconds["cut"] += time.perf_counter() - t
        # Only the re-cut shells are solved again; the others keep their map (shell ids do not change).
        fr2 = _flatten_again(old_cut, cut, fr, np.flatnonzero(fr.needs_disc), "preview", options)
        fr2.seconds["lscm"] += fr.seconds["lscm"]
        fr = fr2
        if options.quality == "final":
            fr = refine(cut, fr, options.slim_iterations, options.slim_tolerance, options.slim_seconds,
                        slim_work=options.slim_work)
    cut, cut_seams, added, fr = _relieve_folds(mesh, cut, cut_seams, added, fr, seconds, options)
    seconds.update(fr.seconds)
    if not np.isfinite(fr.uv).all():
        raise GraphSeamError(f"{mesh.name}: flattening produced non-finite UVs")
    return _finish(mesh, cut, added, fr, seconds, options)


def _relieve_folds(mesh: Mesh, cut, cut_seams: np.ndarray, added: np.ndarray, fr, seconds: dict,
                   options: UnwrapOptions):
    """Up to ``RELIEF_ROUNDS`` rounds (final quality only) of relief cuts for disc shells that still fold, each
    followed by flattening those shells again. Returns ``(cut, cut_seams, added, fr)``; adds to ``seconds``."""
    for _ in range(RELIEF_ROUNDS if options.quality == "final" else 0):
        # A shell that is a disc but still folds (a closed body opened by a two-edge cut, say) gets a slit from
        # its boundary to its farthest point, and those shells are flattened again. Final quality only: the live
        # preview stays fast and shows such folds (the app marks them); every exported map is final.
        folded = np.flatnonzero(folded_shells(cut, fr.uv))
        more = relief_cuts(mesh, cut, folded) if len(folded) else np.zeros(0, dtype=np.int64)
        more = more[~cut_seams[more]]
        if not len(more):
            break
        t = time.perf_counter()
        cut_seams = cut_seams.copy()
        cut_seams[more] = True
        added = np.union1d(added, more)
        old_cut, cut = cut, cut_mesh(mesh, cut_seams)
        seconds["cut"] += time.perf_counter() - t
        lscm_before, slim_before = fr.seconds["lscm"], fr.seconds.get("slim", 0.0)
        # Only the folded shells are flattened again (a relief cut stays inside its shell: shell ids are kept).
        fr = _flatten_again(old_cut, cut, fr, folded, options.quality, options)
        fr.seconds["lscm"] += lscm_before
        fr.seconds["slim"] = fr.seconds.get("slim", 0.0) + slim_before
    return cut, cut_seams, added, fr


def _finish(mesh: Mesh, cut, added: np.ndarray, fr, seconds: dict, options: UnwrapOptions) -> UnwrapResult:
    """Pack the flattened shells ``fr`` of ``cut`` (when ``options.pack``), measure the map and assemble the
    result and its report (``seconds`` gets the pack and distortion times and the total)."""
    t = time.perf_counter()
    utilization = None
    if options.pack:
        packer = options.packer if options.packer != "auto" else ("shelf" if options.quality == "preview"
                                                                   else "xatlas")
        corner_uvs, utilization = (shelf_pack if packer == "shelf" else pack)(
            fr.uv, cut.faces, cut.shell_of_face, cut.shell_of_vertex, cut.n_shells,
            PackOptions(options.padding, options.resolution, options.rotate))
    else:
        corner_uvs = fr.uv[cut.faces]
    seconds["pack"] = time.perf_counter() - t
    t = time.perf_counter()
    rep = distortion_report(mesh, corner_uvs, cut.shell_of_face)
    per_face = rep.pop("per_face")
    used = effective_seams(mesh, cut)
    seconds["distortion"] = time.perf_counter() - t
    seconds["total"] = sum(seconds.values())
    report = {
        "shells": int(cut.n_shells),
        "flips": int(rep["flips"]),
        "seam_length": seam_length(mesh, used),
        **{k: float(rep[k]) for k in FIGURES},
        "utilization": utilization,
        "added_cut_edges": int(len(added)),
        "slim_iterations": int(fr.slim_iterations),
        "seconds": {k: round(float(v), 6) for k, v in seconds.items()},
        "global": {k: float(v) for k, v in rep["global"].items()},
    }
    return UnwrapResult(corner_uvs=corner_uvs, shell_of_face=cut.shell_of_face, face_ratio=per_face["r"],
                        flipped=per_face["flipped"], added_cut_edges=np.asarray(added, dtype=np.int64),
                        seams_used=used, report=report, shell_figures=rep["per_shell"],
                        shell_method=tuple(METHOD_NAMES[m] for m in fr.method))
