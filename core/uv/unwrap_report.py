"""The end of an unwrap: packing, the figures (``core.uv.distortion``), and the report with its added cuts by
reason, the shells that fell back to another method, and one-line warnings for the CLI and the app to show."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from core.mesh import Mesh
from core.uv.cut import CutMesh, effective_seams
from core.uv.distortion import FIGURES, distortion_report, seam_length
from core.uv.distortion_cuts import MAX_DISTORTION
from core.uv.pack import PackOptions, pack, shelf_pack
from core.uv.shell_maps import FALLBACK_REASONS, METHOD_NAMES

REPORT_KEYS = ("shells", "flips", "seam_length", "area_distortion", "log_area_distortion", "angle_distortion",
               "l2_stretch", "symmetric_dirichlet", "utilization", "added_cut_edges", "slim_iterations", "seconds",
               "added_cuts", "split_edges", "max_distortion", "max_angle_distortion", "shells_over_bound",
               "fallback_shells", "warnings")
"""Keys of ``UnwrapResult.report`` (plus ``global``). ``added_cut_edges`` counts every added cut edge;
``added_cuts`` lists them by kind, each ``{"kind", "edges", "reason"}``; ``split_edges`` counts the non-manifold,
inconsistently wound and degenerate-face edges split apart; ``shells_over_bound`` the shells still over the
distortion bound (None without one); ``fallback_shells`` lists ``{"shell", "faces", "method", "reason"}``;
``warnings`` is a list of one-line messages."""

CUT_REASONS = {
    "degenerate": "cut out {n} zero-area 3D faces, which LSCM and SLIM cannot weigh",
    "disc": "opened closed shells and cut handles or joined holes so that every shell flattens",
    "relief": "slit shells that still folded from their boundary to their farthest point",
    "distortion": "shells exceeded the distortion bound: cut from their boundary to their most stretched vertex, "
                  "in {rounds} rounds",
    "distortion charts": "{rounds} shells still over the distortion bound after the rounds of distortion cuts: cut "
                         "into xatlas' charts of each shell alone",
    "fallback": "cut shells that no solver could flatten into xatlas charts or single triangles",
}
CUT_ORDER = ("degenerate", "disc", "relief", "distortion", "distortion charts", "fallback")


@dataclass(frozen=True, eq=False)
class UnwrapResult:
    """A UV map and its figures.

    Attributes:
        corner_uvs: ``(F, 3, 2)`` UV per face corner, packed into the unit square (when ``options.pack``).
        shell_of_face: ``(F,)`` int64 shell id.
        face_ratio: ``(F,)`` r_f = a_f / A_f after per-shell scaling (the paper's D_f).
        flipped: ``(F,)`` bool flipped or zero-area UV faces (see core.uv.distortion).
        added_cut_edges: ``(K,)`` int64 canonical edge ids cut beyond the given seams (every kind).
        seams_used: ``(E,)`` bool edges that really cut the map: the input seams that open the surface, the
            added cuts, and the split non-manifold or inconsistently wound edges (a lone seam edge whose
            endpoints no other seam splits cuts nothing and is dropped).
        report: the figures (keys ``REPORT_KEYS`` plus ``global`` with the globally scaled figures).
        shell_figures: per shell, the figures and face count.
        shell_method: per shell, how it was flattened (``"lscm"``, ``"tutte"``, ``"slim"``).
        added_cuts: the added cut edges by kind (``"disc"``, ``"relief"``, ``"distortion"``, ``"degenerate"``,
            ``"fallback"``), each ``(K,)`` int64 canonical edge ids (kinds without edges are left out).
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
    added_cuts: dict = field(default_factory=dict)


def _pack(cut: CutMesh, fr, options):
    if not options.pack:
        return fr.uv[cut.faces], None
    packer = options.packer if options.packer != "auto" else ("shelf" if options.quality == "preview" else "xatlas")
    return (shelf_pack if packer == "shelf" else pack)(fr.uv, cut.faces, cut.shell_of_face, cut.shell_of_vertex,
                                                       cut.n_shells,
                                                       PackOptions(options.padding, options.resolution,
                                                                   options.rotate))


def finish(mesh: Mesh, cut: CutMesh, fr, cuts: dict, seconds: dict, options, rescued: list = (),
           split_edges: int = 0, rounds: dict | None = None, slim_iterations: int | None = None) -> UnwrapResult:
    """Pack the flattened shells ``fr`` of ``cut`` (when ``options.pack``), measure the map and assemble the
    result and its report (``seconds`` gets the pack and distortion times and the total). ``cuts``: added source
    edge ids by kind; ``rescued``: the shells :func:`core.uv.rescue.rescue` re-solved."""
    t = time.perf_counter()
    corner_uvs, utilization = _pack(cut, fr, options)
    seconds["pack"] = time.perf_counter() - t
    t = time.perf_counter()
    rep = distortion_report(mesh, corner_uvs, cut.shell_of_face)
    per_face = rep.pop("per_face")
    used = effective_seams(mesh, cut)
    seconds["distortion"] = time.perf_counter() - t
    seconds["total"] = sum(v for k, v in seconds.items() if k != "total")
    added = np.unique(np.concatenate([np.zeros(0, np.int64)] + list(cuts.values()))).astype(np.int64)
    bound = options.bound
    over = None
    if bound is not None:
        over = int(sum(s["area_distortion"] > bound.area or s["angle_distortion"] > bound.angle or s["flips"] > 0
                       for s in rep["per_shell"]))
    fallback = _fallback_shells(cut, fr, rescued)
    report = {
        "shells": int(cut.n_shells),
        "flips": int(rep["flips"]),
        "seam_length": seam_length(mesh, used),
        **{k: float(rep[k]) for k in FIGURES},
        "utilization": utilization,
        "added_cut_edges": int(len(added)),
        "slim_iterations": int(fr.slim_iterations if slim_iterations is None else slim_iterations),
        "seconds": {k: round(float(v), 6) for k, v in seconds.items()},
        "added_cuts": _cut_list(cuts, bound, rounds or {}),
        "split_edges": int(split_edges),
        "max_distortion": None if bound is None else bound.area,
        "max_angle_distortion": None if bound is None else bound.angle,
        "shells_over_bound": over,
        "fallback_shells": fallback,
        "global": {k: float(v) for k, v in rep["global"].items()},
    }
    report["warnings"] = warnings_of(report, options)
    return UnwrapResult(corner_uvs=corner_uvs, shell_of_face=cut.shell_of_face, face_ratio=per_face["r"],
                        flipped=per_face["flipped"], added_cut_edges=added, seams_used=used, report=report,
                        shell_figures=rep["per_shell"], shell_method=tuple(METHOD_NAMES[m] for m in fr.method),
                        added_cuts={k: cuts[k] for k in CUT_ORDER if k in cuts})


def _cut_list(cuts: dict, bound, rounds: dict) -> list:
    """``[{"kind", "edges", "reason"}]`` of the added cuts, in the order they were made."""
    out = []
    for kind in CUT_ORDER:
        if kind not in cuts:
            continue
        n = len(cuts[kind])
        reason = CUT_REASONS[kind].format(n=n, rounds=rounds.get(kind, "?"))
        if kind == "distortion" and bound is not None:
            splits = rounds.get("distortion splits", 0)
            reason = (f"shells exceeded area distortion {bound.area:g} or angle distortion {bound.angle:g}: cut "
                      f"from their boundary to their most stretched vertex, in {rounds.get(kind, '?')} rounds"
                      + (f"; {splits} shells that slits did not relieve split in two" if splits else ""))
        out.append({"kind": kind, "edges": int(n), "reason": reason})
    return out


def _fallback_shells(cut: CutMesh, fr, rescued) -> list:
    """Shells that did not flatten by LSCM (Tutte starts) or that the rescue re-solved, by shell id."""
    out = {r["shell"]: dict(r, reason="still folded or not finite after every other step") for r in rescued}
    if fr.fallback is not None:
        faces = np.bincount(cut.shell_of_face, minlength=cut.n_shells)
        for s in np.flatnonzero(fr.fallback).tolist():
            if s not in out:
                method = "tutte" + ("+slim" if METHOD_NAMES[fr.method[s]] == "slim" else "")
                out[s] = {"shell": s, "faces": int(faces[s]), "method": method,
                          "reason": FALLBACK_REASONS[int(fr.fallback[s])]}
    return [out[s] for s in sorted(out)]


def warnings_of(report: dict, options) -> list:
    """One-line warnings about a map: anything a user should know before shipping it."""
    out = []
    if report["flips"]:
        out.append(f"{report['flips']} flipped or zero-area UV faces"
                   + (" (a preview map: the final unwrap removes them)" if options.quality == "preview" else ""))
    if options.quality == "final" and options.slim_iterations > 0 and report["slim_iterations"] == 0:
        out.append("slim_iterations: 0: SLIM refined no shell, the map is the LSCM/Tutte start")
    fb = report["fallback_shells"]
    if fb:
        kinds = sorted({f"{f['method']} ({f['reason']})" for f in fb})
        out.append(f"{len(fb)} shells fell back from LSCM: " + "; ".join(kinds))
    if report["split_edges"]:
        out.append(f"{report['split_edges']} non-manifold, inconsistently wound or degenerate-face edges were split "
                   "apart (as Blender and xatlas do)")
    if report["max_distortion"] is None and options.quality == "final" and report["area_distortion"] > 2 * MAX_DISTORTION:
        out.append(f"area distortion {report['area_distortion']:.3g} without a distortion bound "
                   f"(max_distortion=None): shells may look stretched")
    if report["shells_over_bound"]:
        out.append(f"{report['shells_over_bound']} of {report['shells']} shells still exceed the distortion bound "
                   f"(area {report['max_distortion']:g}, angle {report['max_angle_distortion']:g})")
    return out
