"""The last resort for a shell that is still broken (non-finite, folded or with zero-area UV faces) after every
other step of an unwrap: it is re-solved from a Tutte embedding (then SLIM), and if that fails too it is cut into
xatlas' charts of that shell alone, and as the very last step into its single triangles, which always flatten.
Every step says which shells it took, so the unwrap report can list them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import xatlas

from core.mesh import Mesh, seams_from_corner_uvs
from core.uv.cut import CutMesh, cut_mesh, make_discs
from core.uv.flatten import flatten, tutte
from core.uv.shell_maps import (METHOD_TUTTE, carry_result, degenerate_faces, folded_faces, normalize_shells,
                                shell_submesh)
from core.uv.slim import refine

RESCUE_METHODS = ("tutte", "xatlas charts", "triangles")


def broken_shells(cut: CutMesh, uv: np.ndarray, folds: bool = True) -> np.ndarray:
    """``(S,)`` bool: shells with a non-finite, folded or zero-area UV face (zero-area 3D faces excepted; only
    non-finite ones without ``folds``)."""
    bad = folded_faces(cut, uv, degenerate_faces(cut)) if folds else ~np.isfinite(uv[cut.faces]).all(axis=(1, 2))
    return np.bincount(cut.shell_of_face, weights=bad, minlength=cut.n_shells) > 0


def _tutte_again(cut: CutMesh, fr, shells: np.ndarray, options):
    """``fr`` with each of ``shells`` re-solved as a Tutte embedding (then SLIM for final quality)."""
    uv = fr.uv.copy()
    method = fr.method.copy()
    for s in shells.tolist():
        t = tutte(cut, s)
        if t is not None and np.isfinite(t).all():
            verts, _, _ = shell_submesh(cut, np.array([s]))
            uv[verts] = t
            method[s] = METHOD_TUTTE
    uv = normalize_shells(cut, uv, shells)
    out = replace(fr, uv=uv, method=method)
    if options.quality == "final":
        out = refine(cut, out, options.slim_iterations, options.slim_tolerance, options.slim_seconds, shells,
                     options.slim_work)
    return out


def xatlas_chart_cuts(cut: CutMesh, shell: int) -> np.ndarray:
    """Source edge ids between xatlas' charts of one shell (xatlas run on that shell alone)."""
    verts, faces, _ = shell_submesh(cut, np.array([shell]))
    atlas = xatlas.Atlas()
    atlas.add_mesh(np.ascontiguousarray(cut.vertices[verts], dtype=np.float32),
                   np.ascontiguousarray(faces, dtype=np.uint32))
    atlas.generate()
    _, indices, _ = atlas[0]
    if len(indices) != len(faces):
        return np.zeros(0, dtype=np.int64)
    local = Mesh(cut.vertices[verts], faces, name="shell")
    ids = np.stack([indices.astype(np.float64), np.zeros(indices.shape)], -1)
    chart_seams = seams_from_corner_uvs(local, ids, tol=0.5)
    return _source_edges(cut, verts[local.edges[chart_seams]])


def _source_edges(cut: CutMesh, pairs: np.ndarray) -> np.ndarray:
    """Source edge ids of cut-mesh vertex ``pairs (K, 2)`` (each an edge of ``cut``)."""
    e = cut.topology.edges
    n_v = len(cut.vertices)
    keys = e[:, 0] * n_v + e[:, 1]
    q = pairs.min(1) * n_v + pairs.max(1)
    pos = np.clip(np.searchsorted(keys, q), 0, max(len(keys) - 1, 0))
    found = keys[pos] == q if len(keys) else np.zeros(len(q), dtype=bool)
    return np.unique(cut.edge_to_source[pos[found]])


def triangle_cuts(cut: CutMesh, shell: int) -> np.ndarray:
    """Source edge ids of every interior edge of one shell: it falls apart into its triangles."""
    ct = cut.topology
    inner = (ct.edge_face_count == 2) & (cut.shell_of_vertex[ct.edges[:, 0]] == shell)
    return np.unique(cut.edge_to_source[inner])


def rescue(mesh: Mesh, cut: CutMesh, cut_seams: np.ndarray, fr, options):
    """Re-solve every broken shell of the map ``fr`` over ``cut`` (see the module; for a preview only the
    shells with non-finite values, a preview may show folds). Returns ``(cut, cut_seams,
    fr, added source edge ids, rescued)`` with ``rescued`` a list of ``{"faces", "method", "shell"}`` (shell ids
    of the returned cut; a shell cut into charts or triangles is listed once, under its first new shell)."""
    added = np.zeros(0, dtype=np.int64)
    rescued: dict[int, str] = {}
    folds = options.quality == "final"  # a preview may show folds (the final unwrap removes them), never NaN
    bad = np.flatnonzero(broken_shells(cut, fr.uv, folds))
    if len(bad):
        first = [int(np.flatnonzero(cut.shell_of_face == s)[0]) for s in bad.tolist()]
        not_disc = bad[~cut.is_disc[bad]]
        if len(not_disc):
            cut_seams, more, new_cut = make_discs(mesh, cut_seams, shells=not_disc, connect_boundaries=True)
            added = np.union1d(added, more)
            fr = carry_result(cut, new_cut, fr)
            cut = new_cut
        fr = _tutte_again(cut, fr, np.unique(cut.shell_of_face[first]), options)
        rescued = {f: "tutte" for f in first}
    for method, cuts in (("xatlas charts", xatlas_chart_cuts), ("triangles", triangle_cuts)):
        bad = np.flatnonzero(broken_shells(cut, fr.uv, folds))
        if not len(bad):
            break
        more = np.unique(np.concatenate([cuts(cut, int(s)) for s in bad.tolist()]))
        more = more[~cut_seams[more]]
        rescued.update({int(np.flatnonzero(cut.shell_of_face == s)[0]): method for s in bad.tolist()})
        cut_seams = cut_seams.copy()
        cut_seams[more] = True
        added = np.union1d(added, more)
        old_cut, cut = cut, cut_mesh(mesh, cut_seams)
        redo = np.unique(cut.shell_of_face[np.isin(old_cut.shell_of_face, bad)])
        fr = flatten(cut, options.quality, options.slim_iterations, options.slim_tolerance, options.slim_seconds,
                     shells=redo, keep=carry_result(old_cut, cut, fr), slim_work=options.slim_work)
    out = [{"shell": int(cut.shell_of_face[f]), "faces": int((cut.shell_of_face == cut.shell_of_face[f]).sum()),
            "method": m} for f, m in sorted(rescued.items())]
    return cut, cut_seams, fr, added, out
