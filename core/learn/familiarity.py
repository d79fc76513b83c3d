"""How much a mesh is like what a model was trained on, and where a correction would teach it most.

A model's **reference** (:class:`Familiarity`, saved with it as ``familiarity.npz``) summarises the embeddings its
last graph layer gives the edges of its training meshes (up to :data:`PER_MESH` edges per mesh): their mean and
spread, :data:`CLUSTERS` k-means centroids of the standardised embeddings, and ``radius``, the
:data:`QUANTILE` quantile of the training edges' distances to their nearest centroid. An edge's **novelty** is
its distance to the nearest centroid over that radius: above 1, the model saw almost no edge like it.

:func:`assess` gives a mesh's figures: ``unfamiliar`` (the fraction of edges with novelty above 1; about 1 % on
meshes like the training ones by construction), ``uncertain`` (the fraction whose probability is within
:data:`UNCERTAIN_BAND` of the threshold) and ``flagged`` (``unfamiliar`` above :data:`FLAG_UNFAMILIAR`: the mesh
is unlike the training set, so its seams need an artist's look). :func:`teaching_regions` groups the edges where
a correction would teach the model most (uncertain or unfamiliar, scored by both) into connected regions, best
first, for the app to step through. bench/results/familiarity.md has the figures on every mesh of
``../shared/data`` and how the flag threshold was chosen.
"""

from __future__ import annotations

import io
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FILE = "familiarity.npz"
PER_MESH = 3000
CLUSTERS = 64
QUANTILE = 0.99
FLAG_UNFAMILIAR = 0.05
UNCERTAIN_BAND = 0.3
MAX_REFERENCE_MESHES = 40
_MAX_FILE_BYTES = 4_000_000


@dataclass(frozen=True)
class Familiarity:
    """A model's reference embeddings (see the module docstring)."""

    mean: np.ndarray        # (H,)
    scale: np.ndarray       # (H,)
    centroids: np.ndarray   # (K, H), standardised
    radius: float
    meshes: int
    edges: int

    def novelty(self, embeddings: np.ndarray) -> np.ndarray:
        """``(E,)`` distance of each embedding to its nearest centroid, over ``radius``."""
        z = (np.asarray(embeddings, np.float64) - self.mean) / self.scale
        return np.sqrt(_nearest_sq(z, self.centroids)) / self.radius

    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        np.savez(buf, mean=self.mean, scale=self.scale, centroids=self.centroids,
                 info=np.array([self.radius, self.meshes, self.edges], np.float64))
        return buf.getvalue()

    @classmethod
    def read(cls, path: str | Path) -> "Familiarity":
        """Read a reference file; ``ValueError`` naming the problem when it is not one."""
        path = Path(path)
        if path.stat().st_size > _MAX_FILE_BYTES:
            raise ValueError(f"{path}: larger than a familiarity reference can be")
        try:
            with np.load(path, allow_pickle=False) as z:
                mean, scale, cent, info = (np.asarray(z[k], np.float64) for k in ("mean", "scale", "centroids", "info"))
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a familiarity reference ({str(exc)[:120]})") from None
        h = mean.shape[0] if mean.ndim == 1 else -1
        if (h < 1 or scale.shape != (h,) or cent.ndim != 2 or cent.shape[1] != h or info.shape != (3,)
                or not all(np.isfinite(a).all() for a in (mean, scale, cent, info)) or (scale <= 0).any()
                or info[0] <= 0):
            raise ValueError(f"{path}: not a familiarity reference (bad shapes or values)")
        return cls(mean, scale, cent, float(info[0]), int(info[1]), int(info[2]))


def _nearest_sq(z: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """Squared distance of each row of ``z`` to its nearest centroid (in blocks, so memory stays bounded)."""
    out = np.empty(len(z))
    c2 = (centroids ** 2).sum(1)
    for i in range(0, len(z), 65536):
        b = z[i:i + 65536]
        out[i:i + 65536] = np.maximum((b ** 2).sum(1)[:, None] - 2 * b @ centroids.T + c2[None], 0).min(1)
    return out


def _kmeans(z: np.ndarray, k: int, rng: np.random.Generator, iterations: int = 25) -> np.ndarray:
    centroids = z[rng.choice(len(z), k, replace=False)].copy()
    for _ in range(iterations):
        d = (z ** 2).sum(1)[:, None] - 2 * z @ centroids.T + (centroids ** 2).sum(1)[None]
        label = d.argmin(1)
        counts = np.bincount(label, minlength=k)
        sums = np.zeros_like(centroids)
        np.add.at(sums, label, z)
        filled = counts > 0
        centroids[filled] = sums[filled] / counts[filled, None]
    return centroids


def edge_embeddings(mesh, model) -> np.ndarray | None:
    """``(E, H)`` float32: the last graph layer's output per canonical edge, or None when the model's architecture
    has no numpy network (``core.learn.infer.as_numpy``)."""
    from core.learn.dual import edge_values
    from core.learn.infer import as_numpy
    from core.learn.predict import prepared_graph

    try:
        net = as_numpy(model)
    except ValueError:
        return None
    graph = prepared_graph(mesh, net.features, net.config)
    return edge_values(graph.dual, net.network.hidden(graph.x, graph.operators()))


def build(meshes, model, per_mesh: int = PER_MESH, clusters: int = CLUSTERS, seed: int = 0) -> Familiarity | None:
    """The reference of ``model`` over ``meshes`` (at most :data:`MAX_REFERENCE_MESHES`, evenly spaced), or None
    when the model has no numpy network or the meshes have too few edges."""
    meshes = list(meshes)
    if len(meshes) > MAX_REFERENCE_MESHES:
        meshes = [meshes[i] for i in np.linspace(0, len(meshes) - 1, MAX_REFERENCE_MESHES).round().astype(int)]
    rng = np.random.default_rng(seed)
    rows = []
    for mesh in meshes:
        h = edge_embeddings(mesh, model)
        if h is None:
            return None
        rows.append(h[rng.choice(len(h), min(per_mesh, len(h)), replace=False)])
    if not rows:
        return None
    emb = np.concatenate(rows).astype(np.float64)
    k = min(clusters, len(emb) // 20)
    if k < 2:
        return None
    mean, scale = emb.mean(0), emb.std(0) + 1e-6
    z = (emb - mean) / scale
    centroids = _kmeans(z, k, rng)
    radius = float(np.quantile(np.sqrt(_nearest_sq(z, centroids)), QUANTILE))
    return Familiarity(mean, scale, centroids, max(radius, 1e-9), len(meshes), len(emb))


@dataclass(frozen=True)
class Assessment:
    """A mesh's familiarity figures (module docstring) and per-edge ``novelty`` and ``uncertainty`` (E,)."""

    unfamiliar: float
    uncertain: float
    flagged: bool
    novelty: np.ndarray
    uncertainty: np.ndarray

    @property
    def confidence(self) -> float:
        """1 - ``unfamiliar``: the share of the mesh like what the model was trained on."""
        return 1.0 - self.unfamiliar

    def summary(self) -> dict:
        return {"confidence": round(self.confidence, 4), "unfamiliar_edges": round(self.unfamiliar, 4),
                "uncertain_edges": round(self.uncertain, 4), "unlike_training": bool(self.flagged)}

    def line(self, reference: str = "the training meshes", sentences: bool = False) -> str:
        """One line for a terminal, or with ``sentences`` capitalised sentences for a panel; ``reference`` names
        what the mesh is compared with."""
        clauses = [f"confidence {self.confidence:.0%}: {self.unfamiliar:.1%} of edges unlike {reference}, "
                   f"{self.uncertain:.1%} uncertain"]
        if self.flagged:
            clauses.append("this mesh is unlike the style set: correct a few seams and retrain")
        if not sentences:
            return " - ".join(clauses)
        return " ".join(c[0].upper() + c[1:] + "." for c in clauses)


def uncertainty(probabilities: np.ndarray, threshold: float = 0.5) -> np.ndarray:
    """``(E,)`` in [0, 1]: 1 at the threshold, 0 at probability 0 or 1."""
    p = np.asarray(probabilities, np.float64)
    t = float(threshold)
    return np.clip(1.0 - np.where(p >= t, (p - t) / max(1 - t, 1e-9), (t - p) / max(t, 1e-9)), 0.0, 1.0)


def predict_and_assess(mesh, model, threshold: float = 0.5, orders: int = 1,
                       seconds: dict | None = None) -> tuple[np.ndarray, "Assessment | None"]:
    """``(probabilities (E,) float32, Assessment or None)``: the model's prediction and, when it carries a
    reference, the mesh's :class:`Assessment` from the same forward pass (``core.learn.predict
    .predict_with_embeddings``); what the pipeline, ``graphseam predict``, the app and the bench call. ``seconds``
    gets the wall time of ``"predict"`` and, when assessed, ``"familiarity"``."""
    from core.learn.predict import predict_with_embeddings  # torch only for a model with a torch network

    timings = {} if seconds is None else seconds
    t = time.perf_counter()
    probabilities, embeddings = predict_with_embeddings(mesh, model, orders=orders,
                                                        embed=getattr(model, "familiarity", None) is not None)
    timings["predict"] = time.perf_counter() - t
    if embeddings is None:
        return probabilities, None
    t = time.perf_counter()
    found = assess(mesh, model, probabilities, threshold, embeddings)
    timings["familiarity"] = time.perf_counter() - t
    return probabilities, found


def assess(mesh, model, probabilities: np.ndarray, threshold: float = 0.5,
           embeddings: np.ndarray | None = None) -> Assessment | None:
    """The mesh's :class:`Assessment` under ``model`` (None when the model carries no reference)."""
    ref = getattr(model, "familiarity", None)
    if ref is None:
        return None
    if embeddings is None:
        embeddings = edge_embeddings(mesh, model)
        if embeddings is None:
            return None
    nov = ref.novelty(embeddings)
    unc = uncertainty(probabilities, threshold)
    unfamiliar = float(np.mean(nov > 1.0)) if len(nov) else 0.0
    uncertain = float(np.mean(unc > 1.0 - UNCERTAIN_BAND)) if len(unc) else 0.0
    return Assessment(unfamiliar, uncertain, unfamiliar > FLAG_UNFAMILIAR, nov, unc)


@dataclass(frozen=True)
class Region:
    """Connected edges where a correction would teach the model most: ``edges`` (canonical ids), ``score`` (the
    sum of their teaching values), ``center`` (3,), ``radius`` and ``normal`` (3,), the area-weighted normal of
    the faces along them (for a camera looking at the region from outside)."""

    edges: np.ndarray
    score: float
    center: np.ndarray
    radius: float
    normal: np.ndarray


def teaching_value(assessment: Assessment) -> np.ndarray:
    """``(E,)`` in [0, 1]: the larger of an edge's uncertainty and how far past the reference it lies."""
    return np.maximum(assessment.uncertainty, np.clip(assessment.novelty - 1.0, 0.0, 1.0))


def teaching_regions(mesh, assessment: Assessment, top: int = 10, cutoff: float = 0.5,
                     min_edges: int = 3) -> list[Region]:
    """Up to ``top`` regions of edges with teaching value above ``cutoff`` (edges joined when they share a vertex),
    with at least ``min_edges`` edges, highest total value first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    value = teaching_value(assessment)
    chosen = np.flatnonzero(value > cutoff)
    if not len(chosen):
        return []
    ends = mesh.edges[chosen]
    n = mesh.n_vertices
    graph = coo_matrix((np.ones(len(chosen)), (ends[:, 0], ends[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    comp = label[ends[:, 0]]
    scores = np.bincount(comp, weights=value[chosen])
    sizes = np.bincount(comp)
    order = [c for c in np.argsort(-scores, kind="stable") if sizes[c] >= min_edges][:top]
    mid = mesh.vertices[ends].mean(1)
    tri = mesh.vertices[mesh.faces]
    face_normal = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])   # area-weighted
    edge_faces = mesh.topology.edge_faces
    out = []
    for c in order:
        sel = comp == c
        pts = mid[sel]
        center = pts.mean(0)
        faces = np.unique(edge_faces[chosen[sel]])
        normal = face_normal[faces[faces >= 0]].sum(0)
        length = float(np.linalg.norm(normal))
        out.append(Region(chosen[sel], float(scores[c]), center,
                          float(np.linalg.norm(pts - center, axis=1).max(initial=0.0)),
                          normal / length if length > 0 else np.zeros(3)))
    return out


__all__ = ["Assessment", "FILE", "FLAG_UNFAMILIAR", "Familiarity", "Region", "assess", "build", "edge_embeddings",
           "predict_and_assess", "teaching_regions", "teaching_value", "uncertainty"]
