import pytest

from tests.core.hostile import corpus


@pytest.fixture(scope="session")
def model_dir(tmp_path_factory):
    """A small untrained GCN model folder, shared by the hostile tests."""
    return corpus.tiny_model(tmp_path_factory.mktemp("model") / "m")
