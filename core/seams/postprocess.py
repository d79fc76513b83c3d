"""Seam probabilities to clean seams: threshold, skeletonize, merge small shells, Distortion Steiner Tree, seam ends.

``postprocess(mesh, probabilities, params)`` is the one function the CLI and the app call (the app from live
sliders); the stages are exposed separately for the benchmarks and the app's stats. See docs/postprocess.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from core.errors import GraphSeamError
from core.mesh import Mesh, shell_labels
from core.seams.nested import nested_seams
from core.seams.ends import clean_seam_ends
from core.seams.skeleton import seam_eligible, skeletonize
from core.seams.steiner import distortion_steiner_tree
from core.versioned import from_versioned_dict, to_versioned_dict

POSTPROCESS_SCHEMA_VERSION = 1
STAGES = ("threshold", "skeleton", "merge", "dst", "ends")


@dataclass(frozen=True)
class PostprocessParams:
    """Post-processing settings (JSON-serializable via to_dict/from_dict).

    Attributes:
        threshold: edges with probability >= threshold are seam candidates.
        skeleton_distance: skeleton distance in edges (0 = no thinning).
        min_shell_faces: shells with fewer faces are merged into a neighbour (0 or 1 = keep all).
        dst: run the Distortion Steiner Tree.
        dst_min_weight: floor keeping the DST edge weight ``1 - |D_f1 - D_f2|`` positive.
        dst_keep_seams: DST keeps the seams it is given and adds the tree's connecting edges (the interior seams
            weigh almost nothing in the tree); False: the tree edges replace the interior seams, as in the paper.
        nested: skeleton and small-shell merge nested in the threshold (``core.seams.nested``: raising the
            threshold never adds a seam before DST); False runs the paper's per-threshold thinning
            (``core.seams.skeleton``) and then :func:`merge_small_shells`.
        max_gap: the seam-ends stage (``core.seams.ends``) closes gaps of at most this many edges at open seam
            ends (0 = off).
        gap_min_probability: a gap is closed only when the geometric mean probability of its edges is at least
            this.
        max_spur: the seam-ends stage removes stubs of at most this many edges (0 = off).
        scale_faces: the sizes above (``skeleton_distance``, ``max_gap``, ``max_spur`` in edges,
            ``min_shell_faces`` in faces) are meant for a mesh of this many faces; a mesh of ``F`` faces gets the
            lengths times ``sqrt(F / scale_faces)`` (its edges are that much shorter than on a mesh of
            ``scale_faces`` faces over the same surface) and the face count times ``F / scale_faces``, rounded,
            and at least 1 where the setting is (:meth:`for_mesh`). 0: the sizes are used as they are.
        keep_small_above: a seam edge that would cut off a shell smaller than ``min_shell_faces`` is kept anyway
            when its probability is at least this (nested sweep only; edges arrive from the most probable down, so
            the whole loop closing that shell is at least this probable): an island the model is sure of is the
            artist's (a fingernail, an eyelid), not noise. Above 1: never.
    """

    threshold: float = 0.5
    skeleton_distance: int = 3
    min_shell_faces: int = 25
    dst: bool = True
    dst_min_weight: float = 0.01
    dst_keep_seams: bool = True
    nested: bool = True
    max_gap: int = 2
    gap_min_probability: float = 0.05
    max_spur: int = 2
    spur_max_probability: float = 0.95
    scale_faces: int = 0
    keep_small_above: float = 1.01

    def __post_init__(self):
        if not (0.0 <= float(self.threshold) <= 1.0):
            raise GraphSeamError(f"threshold must be in [0, 1], got {self.threshold}")
        if int(self.skeleton_distance) < 0 or int(self.min_shell_faces) < 0:
            raise GraphSeamError("skeleton_distance and min_shell_faces must be >= 0")
        if int(self.max_gap) < 0 or int(self.max_spur) < 0:
            raise GraphSeamError("max_gap and max_spur must be >= 0")
        if not (0.0 < float(self.gap_min_probability) <= 1.0):
            raise GraphSeamError(f"gap_min_probability must be in (0, 1], got {self.gap_min_probability}")
        if not (0.0 < float(self.dst_min_weight) <= 1.0):
            raise GraphSeamError(f"dst_min_weight must be in (0, 1], got {self.dst_min_weight}")
        if int(self.scale_faces) < 0:
            raise GraphSeamError(f"scale_faces must be >= 0, got {self.scale_faces}")

    def for_mesh(self, mesh: Mesh) -> "PostprocessParams":
        """These settings with the sizes scaled to ``mesh``'s face count (see ``scale_faces``); unchanged when
        ``scale_faces`` is 0."""
        if not self.scale_faces:
            return self
        ratio = mesh.n_faces / float(self.scale_faces)

        def scaled(value: int, factor: float) -> int:
            return max(1, int(round(value * factor))) if value > 0 else 0

        return replace(self, scale_faces=0, skeleton_distance=scaled(self.skeleton_distance, ratio ** 0.5),
                       max_gap=scaled(self.max_gap, ratio ** 0.5), max_spur=scaled(self.max_spur, ratio ** 0.5),
                       min_shell_faces=scaled(self.min_shell_faces, ratio) if self.min_shell_faces > 1
                       else self.min_shell_faces)

    @property
    def seam_ends(self) -> bool:
        """Whether the seam-ends stage runs (it closes gaps or prunes stubs)."""
        return self.max_gap > 0 or self.max_spur > 0

    def with_seam_ends(self, on: bool) -> "PostprocessParams":
        """These settings with the seam-ends stage on (keeping this gap and stub size where set, else the
        defaults) or off (both sizes 0)."""
        if not on:
            return replace(self, max_gap=0, max_spur=0)
        defaults = PostprocessParams()
        return replace(self, max_gap=self.max_gap or defaults.max_gap, max_spur=self.max_spur or defaults.max_spur)

    def to_dict(self) -> dict:
        return to_versioned_dict(self, POSTPROCESS_SCHEMA_VERSION)

    @classmethod
    def from_dict(cls, d: dict) -> "PostprocessParams":
        return from_versioned_dict(cls, d, POSTPROCESS_SCHEMA_VERSION, "postprocess params")


def check_probabilities(mesh: Mesh, probabilities) -> np.ndarray:
    """``(E,)`` float64 probabilities in [0, 1], or a GraphSeamError saying what is wrong."""
    p = np.asarray(probabilities, dtype=np.float64)
    if p.shape != (mesh.n_edges,):
        raise GraphSeamError(f"{mesh.name}: probabilities must have shape ({mesh.n_edges},) (one per canonical "
                             f"edge), got {p.shape}")
    if not np.isfinite(p).all():
        raise GraphSeamError(f"{mesh.name}: probabilities contain NaN or infinite values")
    if len(p) and (p.min() < 0 or p.max() > 1):
        raise GraphSeamError(f"{mesh.name}: probabilities must lie in [0, 1] (got {p.min():.3g}..{p.max():.3g})")
    return p


def threshold_seams(mesh: Mesh, probabilities, threshold: float) -> np.ndarray:
    """``(E,)`` bool seam candidates: probability >= threshold on edges that can be seams."""
    p = check_probabilities(mesh, probabilities)
    return (p >= threshold) & seam_eligible(mesh)


def merge_small_shells(mesh: Mesh, seams: np.ndarray, min_faces: int,
                       probabilities: np.ndarray | None = None) -> np.ndarray:
    """Merge every shell with fewer than ``min_faces`` faces into the neighbour it shares the most seam edges
    with (ties: the larger neighbour), by removing the seams between them; smallest shells first, repeated
    until no small shell has a neighbour. Returns the new seams ``(E,)`` bool."""
    seams = np.asarray(seams, dtype=bool) & mesh.topology.interior
    if min_faces <= 1:
        return seams
    n, shell = shell_labels(mesh, seams)
    size = np.bincount(shell, minlength=n).astype(np.int64)
    if n <= 1 or size.min() >= min_faces:
        return seams
    ef = mesh.topology.edge_faces
    se = np.flatnonzero(seams)
    a, b = shell[ef[se, 0]], shell[ef[se, 1]]
    sep = a != b
    se, a, b = se[sep], a[sep], b[sep]
    adj: list[dict[int, list[int]]] = [dict() for _ in range(n)]
    for e, x, y in zip(se.tolist(), a.tolist(), b.tolist()):
        adj[x].setdefault(y, []).append(e)
        adj[y].setdefault(x, []).append(e)
    size_l = size.tolist()
    alive = [True] * n
    out = seams.copy()
    import heapq

    heap = [(size_l[s], s) for s in range(n) if size_l[s] < min_faces]
    heapq.heapify(heap)
    while heap:
        sz, s = heapq.heappop(heap)
        if not alive[s] or sz != size_l[s] or size_l[s] >= min_faces or not adj[s]:
            continue
        t = max(adj[s], key=lambda k: (len(adj[s][k]), size_l[k], -k))
        out[adj[s][t]] = False
        # Fold s into t.
        del adj[t][s]
        for k, es in adj[s].items():
            if k == t:
                continue
            del adj[k][s]
            adj[t].setdefault(k, []).extend(es)
            adj[k].setdefault(t, []).extend(es)
        adj[s] = {}
        alive[s] = False
        size_l[t] += size_l[s]
        if size_l[t] < min_faces:
            heapq.heappush(heap, (size_l[t], t))
    return out


def postprocess_steps(mesh: Mesh, probabilities, params: PostprocessParams = PostprocessParams(),
                      every_stage: bool = False, preview: bool = False):
    """The one sequence of the post-processing stages, as a generator of ``(stage, seams (E,) bool)``: ``threshold``,
    (with ``every_stage``) ``skeleton``, ``merge``, (with ``preview`` and ``params.dst``) ``preview`` (the seam-ends
    stage on the seams before DST: what the app shows while DST runs), (with ``params.dst``) ``dst``, and ``ends``,
    the final seams, always last. A caller may stop early, time the stages or check a cancel token between them
    (``core.pipeline`` does).

    With ``params.nested`` the skeleton and the merge are one sweep (:func:`core.seams.nested.nested_seams`);
    ``skeleton`` is then that sweep without the small-shell rule, and ``merge`` the sweep with it, so ``merge``
    need not be a subset of ``skeleton``. Sizes are scaled to the mesh first (:meth:`PostprocessParams.for_mesh`)."""
    p = check_probabilities(mesh, probabilities)
    params = params.for_mesh(mesh)
    candidates = (p >= params.threshold) & seam_eligible(mesh)
    yield "threshold", candidates
    skeleton = None
    if every_stage:
        skeleton = _skeleton(mesh, p, candidates, params)
        yield "skeleton", skeleton
    seams = _merged(mesh, p, candidates, params, skeleton)
    yield "merge", seams
    if params.dst:
        if preview:
            yield "preview", ends_seams(mesh, p, seams, params)
        seams = dst_seams(mesh, seams, params)
        yield "dst", seams
    yield "ends", ends_seams(mesh, p, seams, params)


def postprocess_stages(mesh: Mesh, probabilities, params: PostprocessParams = PostprocessParams(),
                       seconds: dict | None = None) -> dict[str, np.ndarray]:
    """The seams ``(E,)`` bool after each stage of :func:`postprocess_steps` (``every_stage``), by stage name; the
    wall time of each stage is written into ``seconds`` when given."""
    out: dict[str, np.ndarray] = {}
    timings = {} if seconds is None else seconds
    t = time.perf_counter()
    for stage, seams in postprocess_steps(mesh, probabilities, params, every_stage=True):
        out[stage] = seams
        timings[stage] = time.perf_counter() - t
        t = time.perf_counter()
    return out


def pre_dst_seams(mesh: Mesh, probabilities, params: PostprocessParams = PostprocessParams()) -> np.ndarray:
    """The seams before DST (threshold, skeleton, small shells) without the intermediate stages."""
    p = check_probabilities(mesh, probabilities)
    params = params.for_mesh(mesh)
    return _merged(mesh, p, threshold_seams(mesh, p, params.threshold), params)


def ends_seams(mesh: Mesh, probabilities, seams: np.ndarray,
               params: PostprocessParams = PostprocessParams()) -> np.ndarray:
    """The seam-ends stage (``core.seams.ends``: close short gaps, prune stubs) with ``params``' settings."""
    p = check_probabilities(mesh, probabilities)
    params = params.for_mesh(mesh)
    return clean_seam_ends(mesh, p, seams, seam_eligible(mesh), max_gap=int(params.max_gap),
                           min_probability=float(params.gap_min_probability), max_spur=int(params.max_spur),
                           spur_max_probability=float(params.spur_max_probability),
                           min_shell_faces=int(params.min_shell_faces))


def _skeleton(mesh: Mesh, p: np.ndarray, candidates: np.ndarray, params: PostprocessParams) -> np.ndarray:
    """The skeleton stage: the nested sweep without the small-shell rule, or the paper's thinning."""
    d = int(params.skeleton_distance)
    return nested_seams(mesh, p, candidates, d) if params.nested else skeletonize(mesh, candidates, p, d)


def _merged(mesh: Mesh, p: np.ndarray, candidates: np.ndarray, params: PostprocessParams,
            skeleton: np.ndarray | None = None) -> np.ndarray:
    """The seams before DST: the nested sweep with the small-shell rule, or the paper's merge of its skeleton
    (``skeleton`` when the caller already has it)."""
    d, m = int(params.skeleton_distance), int(params.min_shell_faces)
    if params.nested:
        return nested_seams(mesh, p, candidates, d, m, float(params.keep_small_above))
    if skeleton is None:
        skeleton = _skeleton(mesh, p, candidates, params)
    return merge_small_shells(mesh, skeleton, m, p)


def postprocess(mesh: Mesh, probabilities, params: PostprocessParams = PostprocessParams()) -> np.ndarray:
    """Seam probabilities ``(E,)`` to seams ``(E,)`` bool: the last step of :func:`postprocess_steps`."""
    for _stage, seams in postprocess_steps(mesh, probabilities, params):
        pass
    return seams


def dst_seams(mesh: Mesh, seams: np.ndarray, params: PostprocessParams = PostprocessParams()) -> np.ndarray:
    """The Distortion Steiner Tree step with ``params``' settings (the seams before DST in, the final seams out)."""
    return distortion_steiner_tree(mesh, seams, min_weight=params.dst_min_weight, keep_seams=params.dst_keep_seams)
