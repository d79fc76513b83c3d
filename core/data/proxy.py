"""MakeHuman proxies and garments on generated bodies: the ``.proxy`` / ``.mhclo`` fitting.

A proxy (an alternative body topology) or a garment stores, after its ``verts 0`` line, one line per vertex of its
OBJ: either ``<base v>`` (the vertex sits on that base vertex) or ``<v1> <v2> <v3> <w1> <w2> <w3> <dx> <dy> <dz>``:

    position = w1 * B[v1] + w2 * B[v2] + w3 * B[v3] + (dx * sx, dy * sy, dz * sz)

where ``B`` are the base mesh's vertex positions (all of ``base.obj``'s vertices, helpers included) and each axis
scale ``s`` is the current distance along that axis between the two base vertices of its ``x_scale`` /
``y_scale`` / ``z_scale`` line, over the distance stored there (``../shared/data/makehuman/PROVENANCE.md``,
"Proxies / clothes fitting"). A proxy fitted to a generated body (:class:`core.data.family.BodyFamily`) keeps its
own topology and UVs, so it carries its artist's seams onto a new shape: :func:`fitted_meshes` makes a training
family of a proxy the way MH10000 is one of the base body. Garments (``.mhclo``) and some proxies (``female1605``:
50 vertices) are fitted to the helper vertices, so the base positions must be the whole base's on the same draw.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.errors import GraphSeamError
from core.limits import MAX_INSTANCED_FACES
from core.mesh import Mesh

AXES = {"x_scale": 0, "y_scale": 1, "z_scale": 2}


class ProxyError(GraphSeamError):
    """A ``.proxy`` / ``.mhclo`` file that cannot be read or does not fit its mesh."""


@dataclass(frozen=True)
class ProxyFitting:
    """The fitting of one proxy: per vertex three base vertices ``refs (N, 3)``, their ``weights (N, 3)`` and an
    ``offsets (N, 3)`` in stored units; ``scales[axis] = (v1, v2, stored distance)`` (None: that axis unscaled)."""

    path: Path
    refs: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray
    scales: tuple

    @property
    def n_vertices(self) -> int:
        return len(self.refs)

    def positions(self, base_positions: np.ndarray) -> np.ndarray:
        """``(N, 3)`` proxy positions on the base positions ``(B, 3)`` (every vertex of ``base.obj``)."""
        base = np.asarray(base_positions, dtype=np.float64)
        if base.ndim != 2 or base.shape[1] != 3 or len(base) <= int(self.refs.max(initial=0)):
            raise ProxyError(f"{self.path}: refers to base vertex {int(self.refs.max(initial=0))}, but the base has "
                             f"{len(base)} vertices")
        scale = np.ones(3)
        for axis, entry in enumerate(self.scales):
            if entry is not None:
                v1, v2, dist = entry
                scale[axis] = abs(base[v1, axis] - base[v2, axis]) / dist
        return np.einsum("nk,nkd->nd", self.weights, base[self.refs]) + self.offsets * scale


def read_proxy(path: str | Path) -> ProxyFitting:
    """Parse a ``.proxy`` or ``.mhclo`` file (the fitting only; other header lines are ignored)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise ProxyError(f"{path}: cannot read ({exc.strerror or exc})") from None
    scales: list = [None, None, None]
    refs, weights, offsets = [], [], []
    in_verts = False
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].split()
        if not line:
            continue
        if not in_verts:
            if line[0] in AXES and len(line) == 4:
                dist = _number(path, number, line[3])
                if dist > 0:
                    scales[AXES[line[0]]] = (_index(path, number, line[1]), _index(path, number, line[2]), dist)
            elif line[0] == "verts":
                in_verts = True
            continue
        if not line[0].lstrip("-").isdigit():  # the next section (e.g. "weights", "delete_verts")
            break
        if len(line) == 1:
            v = _index(path, number, line[0])
            refs.append((v, v, v)), weights.append((1.0, 0.0, 0.0)), offsets.append((0.0, 0.0, 0.0))
        elif len(line) >= 9:
            refs.append(tuple(_index(path, number, t) for t in line[:3]))
            weights.append(tuple(_number(path, number, t) for t in line[3:6]))
            offsets.append(tuple(_number(path, number, t) for t in line[6:9]))
        else:
            raise ProxyError(f"{path}: line {number}: a vertex line has 1 or 9 numbers, got {len(line)}")
        if len(refs) > MAX_INSTANCED_FACES:  # as many vertices as the largest mesh has faces
            raise ProxyError(f"{path}: more than {MAX_INSTANCED_FACES} vertices")
    if not refs:
        raise ProxyError(f"{path}: no vertex lines after 'verts 0' (not a MakeHuman proxy file?)")
    return ProxyFitting(path, np.asarray(refs, dtype=np.int64), np.asarray(weights, dtype=np.float64),
                        np.asarray(offsets, dtype=np.float64), tuple(scales))


def _index(path: Path, number: int, token: str) -> int:
    try:
        value = int(token)
    except ValueError:
        raise ProxyError(f"{path}: line {number}: {token!r} is not a vertex index") from None
    if value < 0:
        raise ProxyError(f"{path}: line {number}: negative vertex index {value}")
    return value


def _number(path: Path, number: int, token: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise ProxyError(f"{path}: line {number}: {token!r} is not a number") from None
    if not np.isfinite(value):
        raise ProxyError(f"{path}: line {number}: {token!r} is not finite")
    return value


def fitted_meshes(proxy_obj: str | Path, bodies: list[Mesh], whole) -> list[Mesh]:
    """The proxy or garment of ``proxy_obj`` (its ``.proxy`` / ``.mhclo`` beside it) fitted to each generated body.

    ``bodies`` carry ``metadata["family"]`` (:meth:`core.data.family.BodyFamily.body`); ``whole`` is a
    :class:`~core.data.family.BodyFamily` of the whole base (``group=None``: helpers included, which garments and
    some proxies are fitted to) on the same targets, which gives each body's positions of every base vertex."""
    mesh, fitting = _proxy_source(str(Path(proxy_obj).resolve()))
    out = []
    for body in bodies:
        base = whole.positions(whole.weights_of(body.metadata["family"]))
        fitted = mesh.with_vertices(fitting.positions(base), name=f"{Path(proxy_obj).stem}_{body.name}")
        fitted.metadata["family"] = dict(body.metadata.get("family", {}))
        out.append(fitted)
    return out


@lru_cache(maxsize=8)
def _proxy_source(proxy_obj: str) -> tuple[Mesh, ProxyFitting]:
    """The proxy's mesh and its fitting, read once per process (a dataset fits each proxy to many bodies)."""
    from core.io import load_mesh

    proxy_obj = Path(proxy_obj)
    fitting_file = next((p for p in (proxy_obj.with_suffix(".proxy"), proxy_obj.with_suffix(".mhclo"))
                         if p.is_file()), None)
    if fitting_file is None:
        raise ProxyError(f"{proxy_obj}: no .proxy or .mhclo file beside it")
    fitting = read_proxy(fitting_file)
    mesh = load_mesh(proxy_obj)
    if mesh.n_vertices != fitting.n_vertices:
        raise ProxyError(f"{fitting_file}: {fitting.n_vertices} vertex lines for the {mesh.n_vertices} vertices of "
                         f"{proxy_obj.name}")
    return mesh, fitting
