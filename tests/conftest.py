import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMP_NUM_THREADS", "2")

DATA = ROOT.parent / "shared" / "data"


def require_data(*parts: str) -> Path:
    """Path under ../shared/data, or skip the test with a clear reason when the folder is absent."""
    path = DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"needs the shared artist meshes at {path} (../shared/data is absent here)")
    return path


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return require_data()


@pytest.fixture(scope="session")
def mh_body():
    """The MakeHuman base body group (13380 vertices, 1133 seams)."""
    from core.io import load_mesh

    return load_mesh(require_data("makehuman", "base", "base.obj"), group="body")
