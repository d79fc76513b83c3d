import numpy as np
import pytest

from core.data.augment import augment
from core.cli import main as cli_main
from core.data.demo import demo_character
from core.errors import GraphSeamError, MeshError
from core.io import load_mesh


@pytest.fixture(scope="module")
def creature():
    return demo_character(7)


def test_noise_hits_exactly_the_chosen_fraction_and_keeps_labels(creature):
    copies = augment(creature, copies=3, fraction=0.25, mean=0.0, std=0.2, seed=1)
    assert len(copies) == 3
    n_moved = int(round(0.25 * creature.n_vertices))
    for c in copies:
        moved = np.any(c.vertices != creature.vertices, axis=1)
        assert moved.sum() == n_moved
        assert np.array_equal(np.nonzero(moved)[0], c.metadata["augment"]["moved_vertices"])
        assert np.array_equal(c.faces, creature.faces)
        assert np.array_equal(c.corner_uvs, creature.corner_uvs)
        assert np.array_equal(c.uv_seams, creature.uv_seams)
    assert not np.array_equal(copies[0].vertices, copies[1].vertices)


def test_noise_is_in_mean_edge_lengths(creature):
    (c,) = augment(creature, copies=1, fraction=1.0, mean=0.5, std=0.1, seed=2)
    offsets = (c.vertices - creature.vertices) / creature.mean_edge_length
    assert offsets.mean() == pytest.approx(0.5, abs=0.01)
    assert offsets.std() == pytest.approx(0.1, abs=0.01)
    (z,) = augment(creature, copies=1, fraction=0.5, mean=0.0, std=0.0, seed=2)
    assert np.array_equal(z.vertices, creature.vertices)


def test_seeded(creature):
    a = augment(creature, 2, 0.1, 0.0, 0.3, seed=5)
    b = augment(creature, 1, 0.1, 0.0, 0.3, seed=5)
    assert np.array_equal(a[0].vertices, b[0].vertices)


def test_bad_input(creature):
    with pytest.raises(MeshError, match="no UV map"):
        augment(creature.without_uvs(), 1, 0.5, 0.0, 0.1)
    for args in [(0, 0.5, 0, 0.1), (1, 1.5, 0, 0.1), (1, -0.1, 0, 0.1), (1, 0.5, 0, -1), (1, 0.5, np.nan, 0.1)]:
        with pytest.raises(GraphSeamError):
            augment(creature, *args)


def test_cli_augment(tmp_path, capsys):
    assert cli_main(["--quiet", "demo", "--out", str(tmp_path / "d"), "--count", "1"]) == 0
    src = tmp_path / "d" / "demo_000.obj"
    rc = cli_main(["--quiet", "augment", str(src), "--copies", "2", "--fraction", "0.3", "--mean", "0",
                   "--std", "0.1", "--out", str(tmp_path / "aug")])
    assert rc == 0
    original = load_mesh(src)
    for i in range(2):
        copy = load_mesh(tmp_path / "aug" / f"demo_000_aug_{i:03d}.obj")
        assert copy.n_vertices == original.n_vertices
        assert int(copy.uv_seams.sum()) == int(original.uv_seams.sum())
        moved = np.any(np.abs(copy.vertices - original.vertices) > 1e-7, axis=1)
        assert moved.sum() == round(0.3 * original.n_vertices)
    # A mesh without UVs is refused with the file named.
    bare = tmp_path / "bare.obj"
    bare.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n")
    capsys.readouterr()
    assert cli_main(["--quiet", "augment", str(bare), "--copies", "1", "--fraction", "0.5", "--std", "0.1",
                     "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "bare.obj" in err and "no UV map" in err
