"""The familiarity reference a model carries: built by training, saved and loaded with the model, used by the
pipeline and the CLI; and the teaching regions the app steps through."""

import numpy as np
import pytest

from core.errors import ModelError
from core.learn import familiarity
from core.learn.checkpoint import load_model, save_model
from core.learn.config import TrainConfig
from core.learn.infer import load_inference_model
from core.learn.training import train
from core.mesh import Mesh
from tests.core.learning_meshes import uv_cube


def _sphere(subdivisions=2, squash=1.0):
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    return Mesh(np.asarray(ico.vertices) * [1.0, 1.0, squash], np.asarray(ico.faces), name="sphere")


def _labels(mesh):
    v = mesh.vertices[mesh.edges]
    return (np.abs(v[:, :, 2]).max(1) < 0.3) & mesh.topology.interior


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    meshes = [_sphere(2), _sphere(2, 0.8)]
    result = train([(m, _labels(m)) for m in meshes], [], TrainConfig(max_epochs=2, patience=2))
    path = tmp_path_factory.mktemp("fam") / "model"
    save_model(path, result.model)
    return result.model, path, meshes


def test_training_attaches_a_reference_of_its_meshes(trained):
    model, _, meshes = trained
    ref = model.familiarity
    assert isinstance(ref, familiarity.Familiarity)
    assert ref.meshes == 2 and ref.edges == sum(min(familiarity.PER_MESH, m.n_edges) for m in meshes)
    assert ref.centroids.shape[1] == ref.mean.shape[0] == model.config.hidden
    # By construction about 1 % of the reference's own edges lie past the radius.
    for mesh in meshes:
        nov = ref.novelty(familiarity.edge_embeddings(mesh, model))
        assert nov.shape == (mesh.n_edges,) and np.isfinite(nov).all()
        assert np.mean(nov > 1) <= 0.05


def test_a_mesh_unlike_the_training_set_is_more_unfamiliar(trained):
    from core.learn.predict import predict

    model, _, meshes = trained
    own = familiarity.assess(meshes[0], model, predict(meshes[0], model))
    cube = uv_cube(6)
    foreign = familiarity.assess(cube, model, predict(cube, model))
    assert foreign.unfamiliar > own.unfamiliar
    assert 0 <= own.confidence <= 1 and own.confidence == pytest.approx(1 - own.unfamiliar)
    assert foreign.flagged == (foreign.unfamiliar > familiarity.FLAG_UNFAMILIAR)
    assert "unlike" in foreign.line() and set(foreign.summary()) == {
        "confidence", "unfamiliar_edges", "uncertain_edges", "unlike_training"}


def test_the_reference_is_saved_and_loaded_with_the_model(trained):
    model, path, meshes = trained
    assert (path / familiarity.FILE).is_file()
    for loaded in (load_model(path), load_inference_model(path)):
        assert loaded.familiarity is not None
        a = model.familiarity.novelty(familiarity.edge_embeddings(meshes[0], model))
        b = loaded.familiarity.novelty(familiarity.edge_embeddings(meshes[0], loaded))
        assert np.allclose(a, b, atol=1e-4)


def test_a_damaged_reference_is_refused_naming_the_file(trained, tmp_path):
    import shutil

    _, path, _ = trained
    bad = tmp_path / "bad"
    shutil.copytree(path, bad)
    (bad / familiarity.FILE).write_bytes(b"not a numpy archive")
    for loader in (load_model, load_inference_model):
        with pytest.raises(ModelError, match=familiarity.FILE):
            loader(bad)


def test_a_model_without_a_reference_still_predicts_and_says_nothing(trained, tmp_path):
    import shutil

    from core import pipeline

    _, path, meshes = trained
    plain = tmp_path / "plain"
    shutil.copytree(path, plain)
    (plain / familiarity.FILE).unlink()
    model = load_inference_model(plain)
    assert model.familiarity is None
    result = pipeline.run(meshes[0], model=model, unwrap_map=False)
    assert result.familiarity is None and result.probabilities.shape == (meshes[0].n_edges,)


def test_the_pipeline_reports_the_assessment(trained):
    from core import pipeline
    from core.learn.predict import predict

    model, path, meshes = trained
    loaded = load_inference_model(path)
    result = pipeline.run(meshes[0], model=loaded)
    assert result.familiarity is not None
    assert np.allclose(result.probabilities, predict(meshes[0], loaded), atol=1e-6)
    assert result.report()["familiarity"] == result.familiarity.summary()


def test_uncertainty_peaks_at_the_threshold():
    u = familiarity.uncertainty(np.array([0.0, 0.15, 0.3, 0.65, 1.0]), threshold=0.3)
    assert u == pytest.approx([0.0, 0.5, 1.0, 0.5, 0.0])


def test_teaching_regions_are_connected_ranked_and_above_the_cutoff():
    mesh = uv_cube(6)
    n = mesh.n_edges
    unc = np.zeros(n)
    v = mesh.vertices[mesh.edges]
    near = np.linalg.norm(v.mean(1) - mesh.vertices.max(0), axis=1)
    unc[near < 0.35] = 0.9    # a patch at one corner
    far = np.linalg.norm(v.mean(1) - mesh.vertices.min(0), axis=1)
    unc[far < 0.25] = 0.7     # a smaller, less certain one at the opposite corner
    found = familiarity.Assessment(0.0, 0.1, False, np.zeros(n), unc)
    regions = familiarity.teaching_regions(mesh, found, min_edges=1)
    assert len(regions) == 2
    assert regions[0].score > regions[1].score
    assert set(regions[0].edges) == set(np.flatnonzero(unc == 0.9))
    for r in regions:
        assert (familiarity.teaching_value(found)[r.edges] > 0.5).all()
        assert np.linalg.norm(r.normal) == pytest.approx(1.0)
        assert r.radius >= 0
    assert familiarity.teaching_regions(mesh, familiarity.Assessment(0, 0, False, np.zeros(n), np.zeros(n))) == []
