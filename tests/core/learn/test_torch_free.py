"""Commands that need no torch do not import it, and prediction with a shipped model imports neither torch nor
torch_geometric: each checked in a fresh interpreter (the import costs seconds: bench/results/startup.md)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
MODEL = ROOT / "resources" / "models" / "default"
HEAVY = ("torch", "torch_geometric")

# Runs the commands one after another in one interpreter and records the heavy modules loaded after each: a
# command that imported one shows it first (the ones before it left sys.modules clean).
PROBE = r"""
import json, sys
from core.cli import main
heavy = json.loads(sys.argv[1])
out = []
for argv in json.loads(sys.argv[2]):
    code = main(["--quiet", *argv])
    out.append({"command": argv[0], "code": code, "loaded": [m for m in heavy if m in sys.modules]})
print(json.dumps(out))
"""


def _probe(commands: list[list[str]]) -> list[dict]:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(HEAVY), json.dumps(commands)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    """A demo creature written as OBJ with UVs (the ``demo`` command itself is among those checked)."""
    from core.data.demo import demo_character
    from core.io.obj import write_obj

    folder = tmp_path_factory.mktemp("torch_free")
    write_obj(folder / "creature.obj", demo_character(0), group="creature", quads=True)
    return folder


def test_commands_without_a_model_never_import_torch(labelled):
    mesh, out = str(labelled / "creature.obj"), labelled
    seams = out / "seams.npz"
    from core.io import load_mesh

    m = load_mesh(mesh)
    np.savez(seams, seams=m.uv_seams, edges=m.edges)
    commands = [["info", mesh], ["demo", "--out", str(out / "demo")],
                ["decimate", mesh, "--faces", "3000", "--out", str(out / "small.obj")],
                ["augment", mesh, "--copies", "1", "--fraction", "0.2", "--std", "0.1", "--out", str(out / "aug")],
                ["unwrap", mesh, "--from-uv", "--quality", "preview", "--out", str(out / "uv.obj")],
                ["unwrap", mesh, "--seams", str(seams), "--quality", "preview", "--out", str(out / "seams.obj")]]
    results = _probe(commands)
    assert [r["code"] for r in results] == [0] * len(commands)
    assert [r["loaded"] for r in results] == [[]] * len(commands), results


def test_predicting_with_the_shipped_model_imports_neither_torch_nor_torch_geometric(labelled):
    mesh = str(labelled / "creature.obj")
    commands = [["predict", mesh, "--model", str(MODEL), "--out", str(labelled / "p.npz"), "--orders", "2"],
                ["eval", "--model", str(MODEL), mesh]]
    results = _probe(commands)
    assert [r["code"] for r in results] == [0, 0]
    assert [r["loaded"] for r in results] == [[], []], results
    with np.load(labelled / "p.npz") as z:
        assert z["probabilities"].shape == (len(z["edges"]),)


def test_unwrap_with_the_shipped_model_does_not_import_torch(labelled):
    mesh = str(labelled / "creature.obj")
    results = _probe([["unwrap", mesh, "--model", str(MODEL), "--quality", "preview", "--out",
                       str(labelled / "m.obj")]])
    assert results[0]["code"] == 0 and results[0]["loaded"] == [], results


def test_the_learning_modules_prediction_needs_import_without_torch():
    code = ("import sys\n"
            "import core.learn.predict, core.learn.infer, core.learn.features, core.learn.dual, core.learn.models\n"
            "import core.learn.models.numpy_network, core.learn.weights_file, core.learn.config, core.pipeline\n"
            "print([m for m in ('torch', 'torch_geometric') if m in sys.modules])")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


def test_blas_thread_limit_is_restored():
    from core.learn.blas_threads import blas_threads, current

    before = current()
    with blas_threads(1):
        assert current() in (None, 1)
    assert current() == before
    with blas_threads(None):
        assert current() == before


def test_blas_limit_holds_until_changed():
    """``limit(n)``: a batch worker holds numpy's OpenBLAS to its one CPU for the rest of its life."""
    from core.learn.blas_threads import current, limit

    before = current()
    try:
        if limit(1):
            assert current() == 1
        else:  # another BLAS, or none found: nothing to hold
            assert current() is None
    finally:
        if before is not None:
            limit(before)
    assert current() == before
