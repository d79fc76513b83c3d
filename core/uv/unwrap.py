"""``unwrap(mesh, seams, options) -> UnwrapResult``: seams to a finished, packed UV map with its figures.

Stages: cut along the seams (any triangle list: non-manifold and inconsistently wound edges are split, zero-area
faces cut out) and add the fewest cuts that make each shell flattenable (``core.uv.cut``), flatten
(``core.uv.flatten``: LSCM, Tutte where LSCM fails, then SLIM for ``quality="final"``), relieve shells that still
fold, cut shells that exceed the distortion bound along their most stretched paths (``core.uv.distortion_cuts``),
rescue any shell still broken (``core.uv.rescue``), measure (``core.uv.distortion``) and pack (``core.uv.pack``).
The report lists every added cut by reason, the shells that fell back to another method, and one-line warnings
(``core.uv.unwrap_report``). The function is pure: the mesh and the seams are not modified.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from core.errors import GraphSeamError, MeshError
from core.mesh import Mesh, check_edge_array
from core.uv.cut import cut_mesh, forced_splits, make_discs
from core.uv.disc_cuts import relief_cuts
from core.uv.distortion_cuts import (DISTORTION_ROUNDS, MAX_DISTORTION, MAX_PATHS, DistortionBound, distortion_paths,
                                     shell_excess, split_in_two)
from core.uv.flatten import flatten
from core.uv.rescue import rescue, xatlas_chart_cuts
from core.uv.shell_maps import METHOD_SLIM, carry_result, degenerate_faces, folded_shells
from core.uv.slim import SLIM_ITERATIONS, SLIM_TOLERANCE, refine
from core.uv.unwrap_report import REPORT_KEYS, UnwrapResult, finish
from core.versioned import from_versioned_dict, to_versioned_dict

__all__ = ["REPORT_KEYS", "UnwrapOptions", "UnwrapResult", "unwrap"]

UNWRAP_SCHEMA_VERSION = 1

SLIM_WORK = 2_500_000
"""Default ``UnwrapOptions.slim_work``: SLIM face-iterations per solve (the full 30 iterations up to ~83k faces,
2 at 1M)."""

DISTORTION_WORK = 500_000
"""Default ``UnwrapOptions.distortion_work``: faces flattened again over all rounds of distortion cuts. Every mesh
up to ~30k faces gets all its rounds; at 1M faces, where one round re-solves shells of hundreds of thousands of
faces (cut, LSCM and SLIM again: minutes and gigabytes), the rounds that do not fit are skipped and the report says
which shells stay over the bound (``bench/results/scaling.md``)."""

RELIEF_ROUNDS = 4
"""At most this many rounds of relief cuts for shells that flatten only with folded faces."""

STALL_GAIN, STALL_ROUNDS = 0.9, 2
"""A shell whose excess over the distortion bound fell by less than 10% in 2 rounds of slits (not necessarily one
after the other) is split in two instead (``core.uv.distortion_cuts.split_in_two``)."""

ROUND_TOLERANCE = 1e-3
"""SLIM's stop within the rounds of distortion cuts (each round's map only decides where the next cut goes); the
re-cut shells are refined to ``UnwrapOptions.slim_tolerance`` once the rounds end."""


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
        max_distortion: the distortion bound of a final unwrap: a shell whose area distortion exceeds it (or
            whose angle distortion exceeds ``max_angle_distortion``, or that has a flipped or zero-area UV face)
            gets extra cuts along its most stretched paths (``core.uv.distortion_cuts``). None: no distortion
            cuts (the map keeps the given seams plus the cuts it needs to flatten at all). Preview unwraps never
            add distortion cuts.
        max_angle_distortion: the angle-distortion bound (None: ``2 * max_distortion``).
        distortion_rounds: at most this many rounds of distortion cuts (one path per exceeding shell and round).
        distortion_work: size-aware budget of those rounds, in faces flattened again (None: none): a round whose
            exceeding shells would take the total past it is not run.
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
    max_distortion: float | None = MAX_DISTORTION
    max_angle_distortion: float | None = None
    distortion_rounds: int = DISTORTION_ROUNDS
    distortion_work: int | None = DISTORTION_WORK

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
        for name in ("slim_work", "distortion_work"):
            if getattr(self, name) is not None and getattr(self, name) < 1:
                raise GraphSeamError(f"{name} must be >= 1 or None")
        for name in ("max_distortion", "max_angle_distortion"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise GraphSeamError(f"{name} must be > 0 or None (no distortion cuts), got {value!r}")
        if self.distortion_rounds < 0:
            raise GraphSeamError("distortion_rounds must be >= 0")

    @property
    def bound(self) -> DistortionBound | None:
        """The distortion bound of a final unwrap (None: no distortion cuts)."""
        if self.quality != "final" or not self.distortion_rounds:
            return None
        return DistortionBound.of(self.max_distortion, self.max_angle_distortion)

    def to_dict(self) -> dict:
        return to_versioned_dict(self, UNWRAP_SCHEMA_VERSION)

    @classmethod
    def from_dict(cls, d: dict) -> "UnwrapOptions":
        return from_versioned_dict(cls, d, UNWRAP_SCHEMA_VERSION, "unwrap options")


@dataclass
class _Work:
    """An unwrap in progress: the cut, its seams, the map, the added cuts by kind and the stage times."""

    mesh: Mesh
    options: UnwrapOptions
    cut: object
    cut_seams: np.ndarray
    fr: object = None
    cuts: dict = field(default_factory=dict)
    rounds: dict = field(default_factory=dict)
    touched: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    seconds: dict = field(default_factory=lambda: {"cut": 0.0, "lscm": 0.0, "slim": 0.0})
    slim_iterations: int = 0

    def record(self, kind: str, edges: np.ndarray) -> None:
        if len(edges):
            self.cuts[kind] = np.union1d(self.cuts.get(kind, np.zeros(0, np.int64)), edges).astype(np.int64)

    def flatten(self, shells=None, keep=None, quality=None, tolerance=None):
        """Flatten ``shells`` (default all; the others keep ``keep``'s map), then cut any shell with holes that
        would not flatten without flips into a disc and flatten it again (:func:`_discs_for_holes`).
        ``tolerance``: SLIM's stop (default the options')."""
        o = self.options
        self.fr = flatten(self.cut, quality or o.quality, o.slim_iterations, tolerance or o.slim_tolerance,
                          o.slim_seconds, shells=shells, keep=keep, slim_work=o.slim_work)
        self._add_seconds(self.fr)
        if self.fr.needs_disc.any() and quality is None:
            _discs_for_holes(self)

    def refine(self, shells=None):
        o = self.options
        self.fr = refine(self.cut, self.fr, o.slim_iterations, o.slim_tolerance, o.slim_seconds, shells,
                         slim_work=o.slim_work)
        self._add_seconds(self.fr)

    def _add_seconds(self, fr):
        for k in ("lscm", "slim"):
            self.seconds[k] += fr.seconds.get(k, 0.0)
        self.slim_iterations = max(self.slim_iterations, int(fr.slim_iterations))

    def cut_more(self, kind: str, more: np.ndarray, shells: np.ndarray, tolerance: float | None = None) -> bool:
        """Add the source edges ``more`` to the cuts (as ``kind``) and flatten the faces of ``shells`` again; the
        other shells keep their map. False when nothing new was cut."""
        more = np.asarray(more, dtype=np.int64)
        more = more[~self.cut_seams[more]]
        if not len(more):
            return False
        t = time.perf_counter()
        self.cut_seams = self.cut_seams.copy()
        self.cut_seams[more] = True
        self.record(kind, more)
        old, self.cut = self.cut, cut_mesh(self.mesh, self.cut_seams)
        self.seconds["cut"] += time.perf_counter() - t
        redo = np.unique(self.cut.shell_of_face[np.isin(old.shell_of_face, shells)])
        self.flatten(shells=redo, keep=carry_result(old, self.cut, self.fr), tolerance=tolerance)
        self.touched = np.union1d(self.touched, np.flatnonzero(np.isin(self.cut.shell_of_face, redo)))
        return True


def _first_faces(cut) -> np.ndarray:
    """``(S,)`` the lowest face id of each shell."""
    first = np.full(cut.n_shells, len(cut.faces), dtype=np.int64)
    np.minimum.at(first, cut.shell_of_face, np.arange(len(cut.faces)))
    return first


def _check_mesh(mesh: Mesh) -> None:
    if mesh.n_faces == 0:
        raise MeshError(mesh.name, "the mesh has no faces to unwrap")
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(mesh.name, "vertex positions contain NaN or infinite values")


def degenerate_cuts(mesh: Mesh) -> np.ndarray:
    """Source edge ids that cut every zero-area face (``core.uv.shell_maps.degenerate_faces``) out into a shell of
    its own, so that LSCM and SLIM flatten the rest of its shell (neither can weigh a face without area)."""
    zero = degenerate_faces(mesh)
    if not zero.any():
        return np.zeros(0, dtype=np.int64)
    edges = np.unique(mesh.topology.face_edges[zero])
    return edges[mesh.topology.interior[edges]]


def unwrap(mesh: Mesh, seams: np.ndarray, options: UnwrapOptions = UnwrapOptions(), *,
           probabilities: np.ndarray | None = None) -> UnwrapResult:
    """Cut ``mesh`` along ``seams`` ``(E,)`` bool (over the canonical edges), flatten, measure and pack.

    ``probabilities`` ``(E,)`` (optional, the seam model's): distortion cuts prefer edges it scores as likely
    seams. Seams on boundary or non-manifold edges are ignored (those edges separate faces anyway). Raises
    ``ValueError`` for an edge array of the wrong length and :class:`MeshError` for an empty or non-finite mesh;
    any other mesh gets a finite map (see ``UnwrapResult.report["warnings"]`` for what it took).
    """
    _check_mesh(mesh)
    seams = check_edge_array(mesh, seams, "seams").astype(bool) & mesh.topology.interior
    if probabilities is not None:
        probabilities = check_edge_array(mesh, probabilities, "probabilities").astype(np.float64)
    t = time.perf_counter()
    degenerate = degenerate_cuts(mesh)
    degenerate = degenerate[~seams[degenerate]]
    start = seams.copy()
    start[degenerate] = True
    cut_seams, added, cut = make_discs(mesh, start)
    work = _Work(mesh=mesh, options=options, cut=cut, cut_seams=cut_seams)
    work.record("degenerate", degenerate)
    work.record("disc", added)
    work.seconds["cut"] += time.perf_counter() - t
    work.flatten()
    _relieve_folds(work)
    _bound_distortion(work, probabilities)
    _charts_over_bound(work)
    t = time.perf_counter()
    work.cut, work.cut_seams, work.fr, more, rescued = rescue(mesh, work.cut, work.cut_seams, work.fr, options)
    work.record("fallback", more)
    work.seconds["rescue"] = time.perf_counter() - t
    if not np.isfinite(work.fr.uv).all():  # unreachable: a shell cut into triangles always flattens
        raise GraphSeamError(f"{mesh.name}: flattening produced non-finite UVs")
    return finish(mesh, work.cut, work.fr, work.cuts, work.seconds, options, rescued=rescued,
                  split_edges=int(forced_splits(mesh).sum()), rounds=work.rounds,
                  slim_iterations=work.slim_iterations)


def _discs_for_holes(work: _Work) -> None:
    """A shell with holes that would not flatten without flips is cut into a disc and flattened again (only
    those shells; the others keep their map)."""
    fr = work.fr
    if not fr.needs_disc.any():
        return
    t = time.perf_counter()
    old = work.cut
    work.cut_seams, more, work.cut = make_discs(work.mesh, work.cut_seams, shells=np.flatnonzero(fr.needs_disc),
                                                connect_boundaries=True)
    work.record("disc", more)
    work.seconds["cut"] += time.perf_counter() - t
    redo = np.unique(work.cut.shell_of_face[np.isin(old.shell_of_face, np.flatnonzero(fr.needs_disc))])
    work.flatten(shells=redo, keep=carry_result(old, work.cut, fr), quality="preview")
    if work.options.quality == "final":
        # Every shell of the last solve but those still needing a disc (the rescue takes them) gets SLIM.
        work.refine(np.flatnonzero(~work.fr.needs_disc & (work.fr.method != METHOD_SLIM)))


def _relieve_folds(work: _Work) -> None:
    """Up to ``RELIEF_ROUNDS`` rounds (final quality only) of relief cuts for disc shells that still fold, each
    followed by flattening those shells again."""
    for _ in range(RELIEF_ROUNDS if work.options.quality == "final" else 0):
        # A shell that is a disc but still folds (a closed body opened by a two-edge cut, say) gets a slit from
        # its boundary to its farthest point, and those shells are flattened again. Final quality only: the live
        # preview stays fast and shows such folds (the app marks them); every exported map is final.
        folded = np.flatnonzero(folded_shells(work.cut, work.fr.uv))
        more = relief_cuts(work.mesh, work.cut, folded) if len(folded) else np.zeros(0, dtype=np.int64)
        if not work.cut_more("relief", more, folded):
            break


def _bound_distortion(work: _Work, probabilities: np.ndarray | None) -> None:
    """Rounds of distortion cuts (``core.uv.distortion_cuts``) while a shell exceeds the bound (final only)."""
    bound = work.options.bound
    if bound is None:
        return
    done = spent = 0
    tolerance = max(work.options.slim_tolerance, ROUND_TOLERANCE)
    last: dict[int, float] = {}
    stalled: dict[int, int] = {}
    for _ in range(work.options.distortion_rounds):
        exceeds, excess, per_face = shell_excess(work.cut, work.fr.uv, bound)
        shells = np.flatnonzero(exceeds)
        if not len(shells):
            break
        cost = int(np.isin(work.cut.shell_of_face, shells).sum())
        if work.options.distortion_work is not None and spent + cost > work.options.distortion_work:
            work.rounds["distortion budget reached"] = 1
            break
        spent += cost
        # A shell is known by its first face (shell ids change when one splits). One whose excess fell by less
        # than 1 - STALL_GAIN in STALL_ROUNDS rounds of slits is split in two instead.
        first = _first_faces(work.cut)
        split = []
        for s in shells.tolist():
            key = int(first[s])
            stalled[key] = stalled.get(key, 0) + (excess[s] > STALL_GAIN * last.get(key, np.inf))
            last[key] = float(excess[s])
            if stalled[key] >= STALL_ROUNDS:
                split.append(s)
                del stalled[key], last[key]  # the half that keeps this key starts afresh
        slit = np.setdiff1d(shells, split)
        paths = np.clip(np.floor(excess[slit]), 1, MAX_PATHS).astype(np.int64)
        more = [distortion_paths(work.cut, per_face, slit, probabilities, paths)] if len(slit) else []
        more += [split_in_two(work.cut, s) for s in split]
        more = np.unique(np.concatenate(more)) if more else np.zeros(0, dtype=np.int64)
        if not work.cut_more("distortion", more, shells, tolerance):
            break
        work.rounds["distortion splits"] = work.rounds.get("distortion splits", 0) + len(split)
        done += 1
    work.rounds["distortion"] = done
    if done and tolerance > work.options.slim_tolerance:
        # The rounds stop SLIM early (ROUND_TOLERANCE); the re-cut shells now get SLIM to the full tolerance,
        # from where they are.
        work.refine(np.unique(work.cut.shell_of_face[work.touched]))


def _charts_over_bound(work: _Work) -> None:
    """A shell still over the bound once the rounds of distortion cuts end is cut into xatlas' charts of that shell
    alone (charts xatlas grows to stay nearly developable) and flattened again; not when the rounds stopped on
    their budget, or when those shells alone exceed it (a huge map keeps the trade-off the budget sets)."""
    bound = work.options.bound
    if bound is None or "distortion budget reached" in work.rounds:
        return
    exceeds, _, _ = shell_excess(work.cut, work.fr.uv, bound)
    shells = np.flatnonzero(exceeds)
    faces = int(np.isin(work.cut.shell_of_face, shells).sum())
    if not len(shells) or (work.options.distortion_work is not None and faces > work.options.distortion_work):
        return
    t = time.perf_counter()
    more = np.unique(np.concatenate([xatlas_chart_cuts(work.cut, int(s)) for s in shells.tolist()]))
    work.seconds["cut"] += time.perf_counter() - t
    if work.cut_more("distortion charts", more, shells):
        work.rounds["distortion charts"] = int(len(shells))
