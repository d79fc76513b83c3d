"""Class 10 (first small finding): a 3M-face mesh over 10 vertices did not finish ``unwrap --model`` in 120 s / 6 GB
(15 GB resident before it was stopped). Loaders drop faces that repeat an earlier one exactly, with a warning, so
such a file is a few hundred faces; a face and its reverse (a two-sided card) both stay."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import MeshRepairWarning
from core.io.validate import drop_duplicate_faces
from core.mesh import Mesh
from core.resources import bundled_model_dir
from tests.core.hostile.harness import run_batch


def test_exact_repeats_are_dropped_and_reversed_faces_kept():
    uv = np.arange(5 * 6, dtype=float).reshape(5, 3, 2)
    # face 1 is face 0 rotated (a repeat), face 2 its reverse (kept), face 4 repeats face 3
    mesh = Mesh(np.eye(4), np.array([[0, 1, 2], [1, 2, 0], [0, 2, 1], [1, 2, 3], [1, 2, 3]]), corner_uvs=uv)
    with pytest.warns(MeshRepairWarning, match="dropped 2 duplicate face"):
        out = drop_duplicate_faces(mesh)
    assert out.faces.tolist() == [[0, 1, 2], [0, 2, 1], [1, 2, 3]]
    assert np.array_equal(out.corner_uvs, uv[[0, 2, 3]]) and out.n_vertices == 4
    assert drop_duplicate_faces(out) is out


def test_three_million_faces_over_ten_vertices_unwrap_in_bounded_time_and_memory(tmp_path):
    rng = np.random.default_rng(0)
    triples = np.array([(a, b, c) for a in range(10) for b in range(10) for c in range(10) if len({a, b, c}) == 3])
    faces = triples[rng.integers(0, len(triples), 3_000_000)] + 1
    path = tmp_path / "many.obj"
    with open(path, "w") as f:
        f.write("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in rng.random((10, 3))))
        np.savetxt(f, faces, fmt="f %d %d %d")
    out = tmp_path / "out.obj"
    result = run_batch([("many", ["unwrap", path, "--model", bundled_model_dir(), "--out", out])], seconds=120,
                       memory=6 << 30)["many"]
    assert result["traceback"] is None and not result["timed_out"], result
    assert result["rc"] == 0, result["stderr"][-2000:]
    assert "duplicate face(s)" in result["stderr"] and out.is_file()
    assert result["max_rss_mb"] < 6 * 1024
