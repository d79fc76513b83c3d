import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.seams import edits
from core.seams.edits import EditError, SeamEdit
from core.mesh import Mesh, edge_ids


def grid_mesh(n: int = 4, spacing: float = 1.0) -> Mesh:
    """(n+1)x(n+1) vertex grid in the z=0 plane, each square split along its (0,0)-(1,1) diagonal."""
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    verts = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]) * spacing
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 2, a + n + 1
            faces += [(a, b, c), (a, c, d)]
    return Mesh(verts, np.array(faces), name="grid")


def test_set_edges_skips_boundary_and_noops():
    mesh = grid_mesh(2)
    labels = np.zeros(mesh.n_edges, bool)
    interior = np.flatnonzero(mesh.topology.interior)
    boundary = np.flatnonzero(mesh.topology.boundary)
    edit = edits.set_edges(mesh, labels, np.r_[boundary[:2], interior[:3]], True)
    assert edit.edge_ids.tolist() == sorted(interior[:3].tolist())
    assert not edit.before.any() and edit.after.all()
    assert edit.added.tolist() == edit.edge_ids.tolist() and len(edit.removed) == 0
    labels2 = edits.apply(labels, edit)
    assert labels2.sum() == 3 and not labels.any()  # input untouched
    assert edits.set_edges(mesh, labels2, interior[:3], True) is None
    assert edits.set_edges(mesh, labels, boundary, True) is None


def test_apply_revert_roundtrip_exact():
    mesh = grid_mesh(3)
    rng = np.random.default_rng(0)
    labels = rng.random(mesh.n_edges) < 0.3
    labels &= mesh.topology.interior
    edit = edits.toggle_edges(mesh, labels, rng.choice(mesh.n_edges, 10, replace=False))
    after = edits.apply(labels, edit)
    assert np.array_equal(edits.revert(after, edit), labels)
    assert (after != labels).sum() == len(edit)


def test_replace_labels_is_the_difference():
    mesh = grid_mesh(3)
    labels = np.zeros(mesh.n_edges, bool)
    new = np.ones(mesh.n_edges, bool)
    edit = edits.replace_labels(mesh, labels, new, "accept prediction")
    assert np.array_equal(edits.apply(labels, edit), mesh.topology.interior)
    assert edit.label == "accept prediction"
    assert edits.replace_labels(mesh, labels, labels) is None


def test_merge_equals_sequential_application():
    mesh = grid_mesh(4)
    rng = np.random.default_rng(1)
    labels = np.zeros(mesh.n_edges, bool)
    steps, current = [], labels
    for _ in range(20):
        e = edits.set_edges(mesh, current, rng.choice(mesh.n_edges, 6), bool(rng.integers(2)))
        steps.append(e)
        current = edits.apply(current, e)
    merged = edits.merge(steps, "brush")
    assert np.array_equal(edits.apply(labels, merged), current)
    assert np.array_equal(edits.revert(current, merged), labels)
    assert merged.label == "brush"
    # add then erase the same edges: nothing left
    add = edits.set_edges(mesh, labels, [steps[0].edge_ids[0]], True)
    erase = edits.set_edges(mesh, edits.apply(labels, add), add.edge_ids, False)
    assert edits.merge([add, erase]) is None


def test_record_validation():
    with pytest.raises(EditError, match="sorted and unique"):
        SeamEdit([3, 1], [False, False], [True, True])
    with pytest.raises(EditError, match="differ in length"):
        SeamEdit([1, 2], [False], [True, True])
    mesh = grid_mesh(2)
    with pytest.raises(EditError, match="seam labels must have shape"):
        edits.set_edges(mesh, np.zeros(3, bool), [0], True)
    with pytest.raises(EditError, match="edge ids must lie"):
        edits.set_edges(mesh, np.zeros(mesh.n_edges, bool), [mesh.n_edges], True)
    edit = SeamEdit([5], [False], [True])
    assert edit.edge_ids.flags.writeable is False


def test_shortest_path_along_grid_row():
    mesh = grid_mesh(4)
    # vertices 0 and 4 lie on the bottom row: the unique shortest path is the 4 row edges.
    path = edits.shortest_path_edges(mesh, 0, 4)
    expected = edge_ids(mesh, np.array([[0, 1], [1, 2], [2, 3], [3, 4]]))
    assert path.tolist() == expected.tolist()
    # corner to corner follows the diagonals (length 4*sqrt(2) < 8)
    diag = edits.shortest_path_edges(mesh, 0, 24)
    assert len(diag) == 4
    assert np.allclose(mesh.edge_lengths[diag].sum(), 4 * np.sqrt(2))
    assert len(edits.shortest_path_edges(mesh, 7, 7)) == 0


def test_shortest_path_disconnected_and_out_of_range():
    a = grid_mesh(1)
    two = Mesh(np.r_[a.vertices, a.vertices + [5, 0, 0]], np.r_[a.faces, a.faces + 4], name="two")
    with pytest.raises(EditError, match="not connected"):
        edits.shortest_path_edges(two, 0, 5)
    with pytest.raises(EditError, match="out of range"):
        edits.shortest_path_edges(two, 0, 99)


def test_brush_geodesic_and_euclidean():
    mesh = grid_mesh(4)
    center = 12  # middle vertex (2, 2)
    # radius 1: the centre and its four axis neighbours are in (diagonal neighbours, sqrt 2 away, are out);
    # selected: the 4 spokes plus the 2 grid diagonals joining neighbours (7-13 and 11-17).
    geo = edits.brush_edges(mesh, center, 1.0, "geodesic")
    inside = {12, 7, 11, 13, 17}
    expected = [i for i, (a, b) in enumerate(mesh.edges.tolist()) if a in inside and b in inside]
    assert geo.tolist() == expected and len(expected) == 6
    euc = edits.brush_edges(mesh, center, 1.5, "euclidean")
    d = np.linalg.norm(mesh.vertices[mesh.edges] - mesh.vertices[center], axis=2)
    assert euc.tolist() == np.flatnonzero((d <= 1.5).all(axis=1)).tolist()
    assert len(edits.brush_edges(mesh, center, 0.5)) == 0
    with pytest.raises(EditError, match="unknown brush metric"):
        edits.brush_edges(mesh, center, 1.0, "manhattan")


def test_nearest_vertex():
    mesh = grid_mesh(2)
    assert edits.nearest_vertex(mesh, [1.9, 0.1, 0]) == 2
    assert edits.nearest_vertex(mesh, [1.9, 0.1, 0], face=0) == 1  # face 0 = (0, 1, 4)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(5, 60))
def test_long_random_undo_redo_sequence_restores_bit_for_bit(seed, n_ops):
    """A random history of edits, undone and redone like an undo stack, reproduces every state exactly."""
    mesh = grid_mesh(5)
    rng = np.random.default_rng(seed)
    labels = (rng.random(mesh.n_edges) < 0.2) & mesh.topology.interior
    states, stack, pos = [labels.copy()], [], 0
    current = labels
    for _ in range(n_ops):
        op = rng.integers(4)
        if op == 0 and pos > 0:  # undo
            pos -= 1
            current = edits.revert(current, stack[pos])
            assert np.array_equal(current, states[pos])
        elif op == 1 and pos < len(stack):  # redo
            current = edits.apply(current, stack[pos])
            pos += 1
            assert np.array_equal(current, states[pos])
        else:
            kind = rng.integers(3)
            if kind == 0:
                e = edits.toggle_edges(mesh, current, rng.choice(mesh.n_edges, rng.integers(1, 5)))
            elif kind == 1:
                a, b = rng.choice(mesh.n_vertices, 2, replace=False)
                e = edits.set_edges(mesh, current, edits.shortest_path_edges(mesh, a, b), True, "path")
            else:
                e = edits.set_edges(mesh, current, edits.brush_edges(mesh, rng.integers(mesh.n_vertices), 1.5),
                                    False, "brush erase")
            if e is None:
                continue
            del stack[pos:], states[pos + 1:]
            current = edits.apply(current, e)
            stack.append(e)
            states.append(current.copy())
            pos += 1
    while pos > 0:
        pos -= 1
        current = edits.revert(current, stack[pos])
    assert np.array_equal(current, labels)
