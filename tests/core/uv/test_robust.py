"""Any triangle list flattens: non-manifold edges and vertices, inconsistent winding, zero-area and duplicate
faces, isolated vertices, many components, solver failures. Every map is finite, flip-free and honest."""

import json
import warnings

import numpy as np
import pytest
import trimesh

from core.mesh import Mesh, shell_labels
from core.uv.cut import cut_mesh, forced_splits
from core.uv.distortion import distortion_report
from core.uv.unwrap import REPORT_KEYS, UnwrapOptions, unwrap
from tests.core.uv.test_cut import grid

NUMERIC = ("shells", "flips", "seam_length", "area_distortion", "log_area_distortion", "angle_distortion",
           "l2_stretch", "symmetric_dirichlet", "added_cut_edges", "slim_iterations", "split_edges")


def valid(mesh, r):
    """The invariants of every unwrap: finite, in the unit square, flip-free, shells matching the cuts used."""
    assert r.corner_uvs.shape == (mesh.n_faces, 3, 2)
    assert np.isfinite(r.corner_uvs).all()
    assert r.corner_uvs.min() >= 0 and r.corner_uvs.max() <= 1
    assert r.report["flips"] == 0 and not r.flipped.any()
    assert set(REPORT_KEYS) <= set(r.report)
    assert np.isfinite([r.report[k] for k in NUMERIC]).all()
    assert r.report["shells"] == shell_labels(mesh, r.seams_used)[0]
    assert isinstance(r.report["warnings"], list) and all(isinstance(w, str) and "\n" not in w
                                                          for w in r.report["warnings"])
    json.dumps(r.report)


def band(n=6, pinch=False):
    """A closed band of ``n`` quads around a hexagonal prism (a cylinder); with ``pinch`` the last quad's top
    vertex is a copy, so the band is a disc whose two ends meet at one bottom vertex (a non-manifold vertex)."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    bottom = np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], 1)
    top = bottom + [0, 0, 1]
    v = np.r_[bottom, top, top[:1] + [0, 0, 1e-3]] if pinch else np.r_[bottom, top]
    f = []
    for i in range(n):
        j = (i + 1) % n
        tj = (2 * n if pinch and j == 0 else n + j)
        f += [(i, j, tj), (i, tj, n + i)]
    return Mesh(v, np.array(f), name="band")


def test_bow_tie_vertex_is_split_and_flattens():
    m = band(6, pinch=True)
    cut = cut_mesh(m, np.zeros(m.n_edges, bool))
    # Vertex 0 is where the ends meet: it gets one cut vertex per fan.
    assert (cut.source_vertex == 0).sum() == 2
    assert cut.n_shells == 1 and cut.is_disc.all()
    r = unwrap(m, np.zeros(m.n_edges, bool))
    valid(m, r)
    # Two squares touching only at a corner: two shells, the corner copied.
    g = grid(2)
    v2 = g.vertices + [2.0, 2.0, 0.0]
    two = Mesh(np.r_[g.vertices, v2[1:]], np.r_[g.faces, np.where(g.faces == 0, 8, g.faces + 8)], name="bowtie")
    r = unwrap(two, np.zeros(two.n_edges, bool))
    valid(two, r)
    assert r.report["shells"] == 2


def test_fin_edge_with_three_faces():
    g = grid(3)
    # A fin: a triangle standing on the interior edge 5-6 of the grid.
    v = np.r_[g.vertices, [[0.5, 0.4, 0.5]]]
    m = Mesh(v, np.r_[g.faces, [[5, 6, len(v) - 1]]], name="fin")
    assert m.topology.nonmanifold.sum() == 1
    assert forced_splits(m)[m.topology.nonmanifold].all()
    for quality in ("preview", "final"):
        r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(quality=quality))
        valid(m, r)
        assert r.report["split_edges"] >= 1


def test_zero_area_face_is_cut_out_and_the_rest_gets_slim():
    g = grid(4)
    v = g.vertices.copy()
    v[6] = 0.5 * (v[0] + v[1])
    m = Mesh(v, g.faces, name="degenerate")
    r = unwrap(m, np.zeros(m.n_edges, bool))
    valid(m, r)
    assert "degenerate" in r.added_cuts and r.report["added_cuts"][0]["kind"] == "degenerate"
    big = np.bincount(r.shell_of_face).argmax()
    assert r.shell_method[big] == "slim"
    # A face that repeats a vertex (zero area by index) joins nothing.
    m2 = Mesh(g.vertices, np.r_[g.faces, [[3, 3, 4]]], name="repeat")
    r = unwrap(m2, np.zeros(m2.n_edges, bool))
    valid(m2, r)


def test_duplicate_faces_and_isolated_vertices():
    g = grid(3)
    f = np.r_[g.faces, g.faces[4:5], g.faces[7:8, ::-1]]
    v = np.r_[g.vertices, [[5.0, 5.0, 5.0]]]  # an isolated vertex
    m = Mesh(v, f, name="duplicates")
    for quality in ("preview", "final"):
        r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(quality=quality))
        valid(m, r)
    # A lone double-sided triangle (two faces, opposite winding) is a closed shell.
    tri = Mesh(np.eye(3), np.array([[0, 1, 2], [0, 2, 1]]), name="pillow")
    r = unwrap(tri, np.zeros(tri.n_edges, bool))
    valid(tri, r)


def test_inconsistent_winding_and_moebius_strip():
    g = grid(4)
    f = g.faces.copy()
    f[9] = f[9, ::-1]
    m = Mesh(g.vertices, f, name="one face reversed")
    r = unwrap(m, np.zeros(m.n_edges, bool))
    valid(m, r)
    assert r.report["split_edges"] == 3 and r.report["shells"] == 2
    # A Moebius strip: no consistent orientation exists; the split edge makes it a disc.
    n = 24
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rim = []
    for s in (-0.3, 0.3):
        rim.append(np.stack([(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) * np.sin(t),
                             s * np.sin(t / 2)], 1))
    v = np.r_[rim[0], rim[1]]
    faces = []
    for i in range(n):
        j = (i + 1) % n
        a, b = (j, n + j) if j else (n, 0)  # half a turn: the rims swap where the strip closes
        faces += [(i, a, b), (i, b, n + i)]
    mob = Mesh(v, np.array(faces), name="moebius")
    for quality in ("preview", "final"):
        r = unwrap(mob, np.zeros(mob.n_edges, bool), UnwrapOptions(quality=quality))
        valid(mob, r)
        assert r.report["split_edges"] >= 1


def test_many_components():
    g = grid(2)
    parts = [(g.vertices + [3.0 * i, 0, 0.1 * i], g.faces + i * g.n_vertices) for i in range(40)]
    m = Mesh(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]), name="forty")
    r = unwrap(m, np.zeros(m.n_edges, bool))
    valid(m, r)
    assert r.report["shells"] == 40


def test_failed_solve_falls_back_and_is_reported(monkeypatch):
    """LSCM returning non-finite values for a shell: it falls back to Tutte (then SLIM), and the report says so."""
    from core.uv import flatten as flatten_module

    real = flatten_module.lscm_shells

    def broken(cut, shells):
        uv = real(cut, shells)
        uv[cut.shell_of_vertex == 0] = np.nan
        return uv

    monkeypatch.setattr(flatten_module, "lscm_shells", broken)
    s = trimesh.creation.icosphere(2)
    m = Mesh(s.vertices, s.faces, name="sphere")
    r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(max_distortion=None))
    valid(m, r)
    fb = r.report["fallback_shells"]
    assert fb and fb[0]["shell"] == 0 and "not finite" in fb[0]["reason"] and fb[0]["method"] == "tutte+slim"
    assert any("fell back" in w for w in r.report["warnings"])


def test_rescue_cuts_a_shell_no_solver_flattens(monkeypatch):
    """A shell whose every start is broken ends in the rescue (xatlas charts, then triangles), never in NaN."""
    from core.uv import flatten as flatten_module
    from core.uv import rescue as rescue_module

    real = flatten_module.lscm_shells

    def broken(cut, shells):
        uv = real(cut, shells)
        big = np.bincount(cut.shell_of_face, minlength=cut.n_shells) > 40
        uv[big[cut.shell_of_vertex]] = np.nan
        return uv

    monkeypatch.setattr(flatten_module, "lscm_shells", broken)
    monkeypatch.setattr(flatten_module, "tutte", lambda cut, shell: None)
    monkeypatch.setattr(rescue_module, "tutte", lambda cut, shell: None)
    g = grid(6)
    r = unwrap(g, np.zeros(g.n_edges, bool))
    valid(g, r)
    assert r.report["fallback_shells"] and "fallback" in r.added_cuts
    assert {f["method"] for f in r.report["fallback_shells"]} & {"xatlas charts", "triangles"}


def test_zero_area_uv_faces_count_as_flips():
    g = grid(2)
    uv = g.vertices[:, :2][g.faces].copy()
    uv[0] = uv[0, [0, 0, 0]]  # face 0 collapsed to a point
    rep = distortion_report(g, uv)
    assert rep["flips"] == 1
    uv = g.vertices[:, :2][g.faces].copy()
    uv[0, 2] = uv[0, 0] + 1e-9 * (uv[0, 2] - uv[0, 0])  # positive but a billionth of its area
    assert distortion_report(g, uv)["flips"] == 1


def test_distortion_bound_adds_cuts_and_can_be_turned_off():
    s = trimesh.creation.icosphere(3)
    m = Mesh(s.vertices, s.faces, name="sphere")
    seams = np.zeros(m.n_edges, bool)
    off = unwrap(m, seams, UnwrapOptions(max_distortion=None))
    valid(m, off)
    assert off.report["max_distortion"] is None and off.report["shells_over_bound"] is None
    assert "distortion" not in off.added_cuts
    on = unwrap(m, seams, UnwrapOptions(max_distortion=0.15))
    valid(m, on)
    assert on.report["shells_over_bound"] == 0
    assert on.report["area_distortion"] <= 0.15 and on.report["angle_distortion"] <= 0.3
    assert off.report["area_distortion"] > 0.15
    kinds = [c["kind"] for c in on.report["added_cuts"]]
    assert "distortion" in kinds and len(on.added_cuts["distortion"]) > 0
    assert on.report["added_cut_edges"] == len(on.added_cut_edges) == sum(c["edges"] for c in on.report["added_cuts"])
    assert on.seams_used[on.added_cuts["distortion"]].all()
    # The rounds' work budget (faces flattened again): one too small for the first round runs none, and the
    # report says the bound is not met.
    tight = unwrap(m, seams, UnwrapOptions(max_distortion=0.15, distortion_work=m.n_faces - 1))
    valid(m, tight)
    assert "distortion" not in tight.added_cuts and tight.report["shells_over_bound"] >= 1
    assert any("exceed the distortion bound" in w for w in tight.report["warnings"])
    # A preview unwrap never adds distortion cuts.
    prev = unwrap(m, seams, UnwrapOptions(quality="preview"))
    assert "distortion" not in prev.added_cuts and prev.report["max_distortion"] is None


def test_a_shell_the_rounds_leave_over_the_bound_is_cut_into_xatlas_charts():
    s = trimesh.creation.icosphere(3)
    m = Mesh(s.vertices, s.faces, name="sphere")
    r = unwrap(m, np.zeros(m.n_edges, bool), UnwrapOptions(max_distortion=0.05, distortion_rounds=1))
    valid(m, r)
    assert len(r.added_cuts["distortion charts"]) > 0  # one round of slits does not bring a sphere to 0.05
    assert r.report["shells_over_bound"] == 0
    assert r.report["area_distortion"] <= 0.05 and r.report["angle_distortion"] <= 0.1
    entry = next(c for c in r.report["added_cuts"] if c["kind"] == "distortion charts")
    assert "xatlas" in entry["reason"] and entry["edges"] == len(r.added_cuts["distortion charts"])


def test_distortion_cuts_prefer_likely_seams():
    s = trimesh.creation.icosphere(3)
    m = Mesh(s.vertices, s.faces, name="sphere")
    seams = np.zeros(m.n_edges, bool)
    # Likely seams: the edges near the meridian plane x = 0 on the half y > 0.
    mid = m.vertices[m.edges].mean(1)
    likely = (np.abs(mid[:, 0]) < 0.12) & (mid[:, 1] > -0.2)
    p = np.where(likely, 0.95, 0.05)
    plain = unwrap(m, seams, UnwrapOptions(max_distortion=0.15))
    guided = unwrap(m, seams, UnwrapOptions(max_distortion=0.15), probabilities=p)
    valid(m, guided)
    share = [likely[r.added_cuts["distortion"]].mean() for r in (plain, guided)]
    assert share[1] > share[0]
    with pytest.raises(ValueError, match="probabilities"):
        unwrap(m, seams, probabilities=np.zeros(3))


def test_options_validate_the_bound():
    from core.errors import GraphSeamError

    with pytest.raises(GraphSeamError, match="max_distortion"):
        UnwrapOptions(max_distortion=0)
    assert UnwrapOptions(max_distortion=None).bound is None
    assert UnwrapOptions().bound.angle == pytest.approx(2 * UnwrapOptions().max_distortion)
    o = UnwrapOptions(max_distortion=0.2, max_angle_distortion=0.5)
    assert UnwrapOptions.from_dict(o.to_dict()) == o


def test_ship_hull_with_non_manifold_edges_and_mixed_winding_flattens():
    """The Dutch ship's hull (19 non-manifold edges, 28 inconsistently wound ones, 269 components) ended in
    "flattening produced non-finite UVs" with any seams that left those edges inside a shell."""
    from core.io import load_mesh
    from tests.conftest import require_data

    path = require_data("godot_demo_projects", "dutch_ship_medium_hull.obj")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the loader's repair warnings
        hull = load_mesh(path)
    assert hull.topology.nonmanifold.sum() > 0
    prev = unwrap(hull, np.zeros(hull.n_edges, bool), UnwrapOptions(quality="preview"))
    assert np.isfinite(prev.corner_uvs).all() and prev.report["split_edges"] >= 19
    final = unwrap(hull, hull.uv_seams)
    valid(hull, final)
    assert final.report["shells_over_bound"] == 0

