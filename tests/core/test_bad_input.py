"""A generated corpus of bad mesh files: each gets one clear message naming the file, from Python and the CLI."""

import os
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from core.errors import MeshError, MeshRepairWarning
from core.io import load_mesh
from core.io.gltf import write_gltf
from tests.core.io.test_gltf import seam_grid

ROOT = Path(__file__).resolve().parents[2]
CLI_TIMEOUT = 120

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def _glb_bytes(tmp: Path) -> bytes:
    write_gltf(tmp / "_ok.glb", seam_grid(2))
    return (tmp / "_ok.glb").read_bytes()


# (file name, content: str | bytes | callable(tmp) -> bytes | None for "do not create", expected fragment)
ERRORS = [
    ("missing.obj", None, "file not found"),
    ("empty.obj", "", "no vertices or faces (empty or not an OBJ file)"),
    ("blank.obj", "\n\n   \n", "no vertices or faces (empty or not an OBJ file)"),
    ("garbage.obj", bytes(range(256)) * 8, "not a text OBJ file (binary data)"),
    ("prose.obj", "Dear reader,\nthis is not a mesh.\n", "no vertices or faces (empty or not an OBJ file)"),
    ("points_only.obj", TRI, "no faces (the file has 3 vertices but no f lines)"),
    ("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "1 vertex position(s) are NaN or infinite (the first is vertex 1)"),
    ("inf.obj", "v 0 0 0\nv inf 0 0\nv 0 -inf 0\nf 1 2 3\n", "2 vertex position(s) are NaN or infinite (the first is vertex 2)"),
    ("overflow.obj", "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n", "1 vertex position(s) are NaN or infinite"),
    ("nan_uv.obj", TRI + "vt nan 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n", "texture coordinates contain NaN or infinite"),
    ("index_high.obj", TRI + "f 1 2 9\n", "line 4: vertex index 9 out of range (the file has 3 so far)"),
    ("index_negative.obj", TRI + "f -1 -2 -9\n", "line 4: vertex index -9 out of range (the file has 3 so far)"),
    ("index_zero.obj", TRI + "f 0 1 2\n", "line 4: vertex index 0 is invalid (OBJ indices start at 1)"),
    ("uv_index_high.obj", TRI + "vt 0 0\nf 1/1 2/2 3/1\n",
     "line 5: texture coordinate index 2 out of range (the file has 1 so far)"),
    ("index_word.obj", TRI + "f 1 two 3\n", "line 4: bad vertex index 'two'"),
    ("two_vertex_face.obj", TRI + "f 1 2\n", "line 4: a face needs at least 3 vertices"),
    ("bad_number.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", "line 2: malformed vertex 'v 1 zero 0'"),
    ("short_vertex.obj", "v 0 0\n", "line 1: malformed vertex 'v 0 0'"),
    ("bad_uv.obj", TRI + "vt a b\n", "line 4: malformed texture coordinate 'vt a b'"),
    ("all_degenerate.obj", TRI + "f 1 1 2\nf 3 3 3\n", "every face is degenerate (repeated vertices); nothing left"),
    ("no_group.obj", TRI + "g body\nf 1 2 3\n", "no group named 'skin'; groups are: body"),
    ("truncated.glb", lambda tmp: _glb_bytes(tmp)[:-40], "truncated GLB file (header says"),
    ("short.glb", b"glTF\x02\x00\x00\x00", "truncated GLB file (8 bytes, shorter than its header)"),
    ("garbage.glb", bytes(range(1, 200)), "not a GLB file (missing the 'glTF' header)"),
    ("empty.glb", b"", "empty file"),
    ("garbage.gltf", "{ this is not json", "not a glTF file (invalid JSON at line 1 column 3"),
    ("array.gltf", "[1, 2, 3]", "not a glTF file (the JSON is not an object)"),
    ("no_meshes.gltf", '{"asset": {"version": "2.0"}}', "no meshes in this glTF file"),
    ("dangling.gltf", '{"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 4}}]}]}',
     "accessor 4 is referenced but does not exist"),
    ("garbage.ply", bytes(range(1, 256)) * 4, "not a PLY file (it does not start with 'ply')"),
    ("header_only.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
     "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
     "truncated PLY data: element 'vertex' needs 12000000000 bytes, 0 left"),
    ("empty.ply", "", "empty file"),
    ("mesh.stl", "solid x\nendsolid x\n", "unsupported file type '.stl' (use one of .obj, .ply, .gltf, .glb)"),
    ("noext", "v 0 0 0\n", "unsupported file type '(no suffix)'"),
]

# (file name, content, expected warning fragment): repaired on load, with a warning saying what changed.
REPAIRS = [
    ("some_degenerate.obj", TRI + "v 1 1 0\nf 1 2 3\nf 2 2 4\n", "dropped 1 degenerate face(s) with repeated vertices"),
    ("nonmanifold.obj", TRI + "v 0 0 1\nv 0 0 -1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
     "1 non-manifold edge(s) (more than two faces); they are kept, but are never seams"),
    ("zero_area.obj", TRI + "v 2 0 0\nf 1 2 3\nf 1 2 4\n", "1 face(s) have zero area"),
]

GROUPS = {"no_group.obj": "skin"}


def _make(tmp: Path, name: str, content) -> Path:
    path = tmp / name
    if content is None:
        return path
    data = content(tmp) if callable(content) else content
    if isinstance(data, str):
        path.write_text(data)
    else:
        path.write_bytes(data)
    return path


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("bad_corpus")
    for name, content, _ in ERRORS + REPAIRS:
        _make(tmp, name, content)
    (tmp / "folder.obj").mkdir()
    os.mkfifo(tmp / "pipe.obj")
    locked = _make(tmp, "locked.obj", TRI + "f 1 2 3\n")
    locked.chmod(0)
    return tmp


SPECIAL = [("folder.obj", "is a folder, not a mesh file"), ("pipe.obj", "not a regular file")]


@pytest.mark.parametrize("name,fragment", [(n, f) for n, _, f in ERRORS] + SPECIAL,
                         ids=[n for n, _, _ in ERRORS] + [n for n, _ in SPECIAL])
def test_load_mesh_error_names_file_and_problem(corpus, name, fragment):
    path = corpus / name
    with pytest.raises(MeshError) as info:
        load_mesh(path, group=GROUPS.get(name))
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert fragment in message, message
    assert info.value.path == str(path)


@pytest.mark.parametrize("name,fragment", [(n, f) for n, _, f in REPAIRS], ids=[n for n, _, _ in REPAIRS])
def test_repairs_warn_and_load(corpus, name, fragment):
    path = corpus / name
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = load_mesh(path)
    messages = [str(w.message) for w in caught if issubclass(w.category, MeshRepairWarning)]
    assert any(m.startswith(f"{path}: ") and fragment in m for m in messages), messages
    assert mesh.n_faces >= 1


def test_unreadable_file(corpus):
    path = corpus / "locked.obj"
    if os.geteuid() == 0:
        # root reads mode-000 files anyway; the folder and pipe cases stand in for unreadable paths.
        assert load_mesh(path).n_faces == 1
    else:
        with pytest.raises(MeshError, match=r"locked\.obj: cannot read file \(Permission denied\)"):
            load_mesh(path)


def test_group_on_ply_is_refused(tmp_path):
    path = tmp_path / "m.ply"
    path.write_text("ply\nformat ascii 1.0\nend_header\n")
    with pytest.raises(MeshError, match=r"m\.ply: --group applies to OBJ and glTF files only"):
        load_mesh(path, group="body")


def _cli(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", "import sys, main; sys.exit(main.cli())", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=CLI_TIMEOUT)


def _info_args(corpus: Path, name: str) -> list[str]:
    return ["info", str(corpus / name)] + (["--group", GROUPS[name]] if name in GROUPS else [])


def _cli_problem(corpus, name, fragment, rc, stderr, stdout) -> str | None:
    expected = f"graphseam info: error: {corpus / name}: "
    if rc != 2 or expected not in stderr or fragment not in stderr or "Traceback" in stderr or stdout:
        return f"{name}: rc={rc} stderr={stderr!r} stdout={stdout[:200]!r}"
    return None


def test_cli_info_reports_every_bad_file(corpus, capsys):
    """Every corpus file through the console entry point, in this process (fast)."""
    import main

    problems = []
    for name, fragment in [(n, f) for n, _, f in ERRORS] + SPECIAL:
        rc = main.cli(_info_args(corpus, name))
        out = capsys.readouterr()
        problems.append(_cli_problem(corpus, name, fragment, rc, out.err, out.out))
    problems = [p for p in problems if p]
    assert not problems, "\n".join(problems)


# One case per reader and per kind of path problem, run as real `graphseam info` processes.
SUBPROCESS_CASES = ["missing.obj", "folder.obj", "pipe.obj", "garbage.obj", "index_negative.obj", "truncated.glb",
                    "dangling.gltf", "garbage.ply", "mesh.stl", "no_group.obj"]


def test_cli_info_exit_status_and_stderr_in_subprocesses(corpus):
    fragments = dict([(n, f) for n, _, f in ERRORS] + SPECIAL)
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(lambda name: (name, _cli(_info_args(corpus, name))), SUBPROCESS_CASES))
    problems = [_cli_problem(corpus, name, fragments[name], proc.returncode, proc.stderr, proc.stdout)
                for name, proc in results]
    problems = [p for p in problems if p]
    assert not problems, "\n".join(problems)


def test_cli_info_warns_on_repairs_and_succeeds(corpus):
    with ThreadPoolExecutor(max_workers=3) as pool:
        results = list(pool.map(lambda c: (c, _cli(["info", "--json", str(corpus / c[0])])), REPAIRS))
    for (name, _, fragment), proc in results:
        assert proc.returncode == 0, proc.stderr
        assert f"warning: {corpus / name}: " in proc.stderr and fragment in proc.stderr
        assert '"faces"' in proc.stdout


def test_mutated_files_give_mesh_errors_from_the_readers(tmp_path):
    """Truncated, byte-flipped and spliced copies of valid files of every format: each loads or raises a
    MeshError written by the reader itself (not load_mesh's safety net), quickly."""
    import time

    import numpy as np

    from core.io.obj import write_obj
    from core.io.ply import write_ply

    grid = seam_grid(3)
    writers = {"a.glb": write_gltf, "a.gltf": write_gltf, "a.ply": write_ply,
               "b.ply": lambda p, m: write_ply(p, m, binary=False), "a.obj": write_obj}
    rng = np.random.default_rng(7)
    slowest, outcomes = 0.0, {"loaded": 0, "error": 0}
    for name, write in writers.items():
        write(tmp_path / name, grid)
        data = (tmp_path / name).read_bytes()
        for trial in range(60):
            d = bytearray(data)
            if trial % 3 == 0:
                d = d[:rng.integers(0, len(d))]
            elif trial % 3 == 1:
                for _ in range(rng.integers(1, 6)):
                    d[rng.integers(0, len(d))] = rng.integers(0, 256)
            else:
                i = rng.integers(0, len(d))
                d = d[:i] + rng.integers(0, 256, rng.integers(1, 20)).astype(np.uint8).tobytes() + d[i:]
            path = tmp_path / ("mutant" + Path(name).suffix)
            path.write_bytes(bytes(d))
            start = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    load_mesh(path)
                    outcomes["loaded"] += 1
                except MeshError as exc:
                    assert str(exc).startswith(f"{path}: ")
                    assert "cannot be read as" not in str(exc), f"{name} trial {trial}: {exc}"
                    outcomes["error"] += 1
            slowest = max(slowest, time.perf_counter() - start)
    assert outcomes["error"] > 150 and sum(outcomes.values()) == 300
    assert slowest < 5.0


def test_reader_slip_still_names_the_file(tmp_path, monkeypatch):
    import core.io.obj

    def slip(path, group=None):
        raise IndexError("list index out of range")

    monkeypatch.setattr(core.io.obj, "read_obj", slip)
    path = tmp_path / "x.obj"
    path.write_text(TRI + "f 1 2 3\n")
    with pytest.raises(MeshError, match=r"x\.obj: cannot be read as OBJ \(IndexError: list index out of range\)"):
        load_mesh(path)


def test_training_mesh_without_uvs_is_named(tmp_path):
    import core.cli.train

    if not hasattr(core.cli.train, "run"):
        pytest.skip("graphseam train is not written yet")
    good = tmp_path / "labelled.obj"
    from core.io.obj import write_obj

    write_obj(good, seam_grid(3))
    bare = tmp_path / "bare.obj"
    bare.write_text(TRI + "v 1 1 0\nf 1 2 3\nf 2 4 3\n")
    proc = _cli(["--quiet", "train", str(good), str(bare), "--epochs", "1", "--out", str(tmp_path / "model")])
    assert proc.returncode == 2, proc.stderr
    assert f"graphseam train: error: {bare}: has no UV map and no seam label sidecar" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "model").exists()
