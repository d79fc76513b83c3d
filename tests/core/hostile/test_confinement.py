"""Classes 1 and 2: a glTF's buffers resolve only to regular files inside the asset's folder, or to data: URIs;
devices and FIFOs are refused at once; reads are bounded by byteLength and by the buffer limit.

Each refusal is one error that says nothing about the target (the same words whether it exists or not), and the
command line turns it into exit status 2 and one line, in a subprocess capped at 2 GiB and a timeout.
"""

from __future__ import annotations

import os
import stat
import time

import pytest

from core.errors import MeshError
from core.io import load_mesh
from core.io.gltf_uri import UriRefused, resolve_asset_uri
from tests.core.hostile import corpus
from tests.core.hostile.harness import assert_clean_error, run_batch

OUTSIDE = ["../../../../etc/passwd", "%2E%2E/%2E%2E/%2E%2E/%2E%2E/etc/passwd", "..%2F..%2F..%2F..%2Fetc%2Fpasswd",
           "/etc/passwd", "%2Fetc%2Fpasswd", "/proc/self/environ", "file:///etc/passwd", "FILE:/etc/passwd",
           "http://example.com/x.bin", "/dev/zero", "../../../../dev/urandom", "sub/../../grid.bin",
           "C:/Windows/win.ini", "\\\\server\\share\\x.bin", "grid.bin%00.png"]
REFUSED = "refused: not a file inside the asset's folder"


@pytest.mark.parametrize("uri", OUTSIDE)
@pytest.mark.parametrize("container", ["gltf", "glb"])
def test_a_uri_outside_the_folder_is_refused_without_touching_it(tmp_path, uri, container):
    path = corpus.external_gltf(tmp_path, uri) if container == "gltf" else corpus.glb_with_uri(tmp_path, uri)
    t = time.perf_counter()
    with pytest.raises(MeshError) as err:
        load_mesh(path)
    assert time.perf_counter() - t < 2
    message = str(err.value)
    assert REFUSED in message and "\n" not in message and len(message) < 400
    assert "root:" not in message and "bytes present" not in message  # nothing of the target leaks


def test_the_refusal_is_the_same_whether_the_target_exists_or_not(tmp_path):
    messages = []
    for uri in ("../../../../etc/passwd", "../../../../etc/no-such-file-here"):
        with pytest.raises(MeshError) as err:
            load_mesh(corpus.external_gltf(tmp_path, uri))
        messages.append(str(err.value).replace(uri, "URI"))
    assert messages[0] == messages[1]


def test_symlinks_are_followed_only_inside_the_folder(tmp_path):
    asset = tmp_path / "asset"
    asset.mkdir()
    (asset / "out.bin").symlink_to("/etc/passwd")
    (asset / "zero.bin").symlink_to("/dev/zero")
    (asset / "sub").mkdir()
    corpus.external_gltf(asset)  # writes grid.bin
    (asset / "sub" / "in.bin").symlink_to(asset / "grid.bin")
    (asset / "up").symlink_to(tmp_path)
    for uri in ("out.bin", "zero.bin", "up/asset/../x.bin", "up/other.bin"):
        with pytest.raises(MeshError, match=REFUSED):
            load_mesh(corpus.external_gltf(asset, uri))
    assert load_mesh(corpus.external_gltf(asset, "sub/in.bin")).n_faces == 18
    assert load_mesh(corpus.external_gltf(asset, "sub/%2E%2E/grid.bin")).n_faces == 18


def test_fifos_devices_and_folders_inside_the_folder_are_refused_at_once(tmp_path):
    corpus.make_fifo(tmp_path / "pipe.bin")
    (tmp_path / "dir.bin").mkdir()
    names = ["pipe.bin", "dir.bin"]
    try:
        os.mknod(tmp_path / "zero.bin", stat.S_IFCHR | 0o666, os.makedev(1, 5))  # /dev/zero's numbers
        names.append("zero.bin")
    except (PermissionError, OSError):
        pass  # not root or no mknod here: the FIFO and the folder still run
    for name in names:
        t = time.perf_counter()
        with pytest.raises(MeshError, match="refused: not a regular file"):
            load_mesh(corpus.external_gltf(tmp_path, name))
        assert time.perf_counter() - t < 2


def test_the_mesh_file_itself_must_be_a_regular_file(tmp_path):
    from core.io.gltf import read_gltf

    fifo = corpus.make_fifo(tmp_path / "pipe.gltf")
    t = time.perf_counter()
    with pytest.raises(MeshError, match="not a regular file"):
        read_gltf(fifo)  # straight to the reader, past load_mesh's own check
    assert time.perf_counter() - t < 2


def test_buffers_are_bounded_by_byte_length_and_the_limit(tmp_path, monkeypatch):
    doc, data = corpus.gltf_parts()
    big = dict(doc, buffers=[{"uri": "grid.bin", "byteLength": 10 ** 12}])
    with pytest.raises(MeshError, match=r"declares 1000000000000 bytes, more than the limit"):
        load_mesh(corpus.external_gltf(tmp_path, doc=big))
    short = dict(doc, buffers=[{"uri": "grid.bin", "byteLength": len(data) + 1}])
    with pytest.raises(MeshError, match="shorter than the buffer's byteLength"):
        load_mesh(corpus.external_gltf(tmp_path, doc=short))
    assert len(data) > 600  # the accessors fit a 600-byte limit, the whole buffer does not
    monkeypatch.setenv("GRAPHSEAM_MAX_BUFFER_BYTES", "600")
    with pytest.raises(MeshError, match="more than the limit of 600"):
        load_mesh(corpus.external_gltf(tmp_path))
    no_length = dict(doc, buffers=[{"uri": "grid.bin"}])
    with pytest.raises(MeshError, match="larger than the limit of 600"):
        load_mesh(corpus.external_gltf(tmp_path, doc=no_length))
    monkeypatch.delenv("GRAPHSEAM_MAX_BUFFER_BYTES")
    path = corpus.external_gltf(tmp_path, doc=dict(doc, buffers=[{"uri": "grid.bin", "byteLength": len(data)}]))
    (tmp_path / "grid.bin").write_bytes(data + b"\xff" * 4096)  # only byteLength bytes are read
    assert load_mesh(path).n_faces == 18


def test_data_uris_and_files_beside_the_asset_still_load(tmp_path):
    assert load_mesh(corpus.external_gltf(tmp_path)).n_faces == 18
    assert load_mesh(corpus.external_gltf(tmp_path, "./grid%2Ebin")).n_faces == 18
    doc, data = corpus.gltf_parts()
    assert load_mesh(corpus.glb(tmp_path, doc, data)).n_faces == 18


def test_resolve_refuses_before_any_file_access(tmp_path):
    with pytest.raises(UriRefused):
        resolve_asset_uri(tmp_path / "a.gltf", "../x.bin")
    with pytest.raises(UriRefused):
        resolve_asset_uri(tmp_path / "a.gltf", 42)
    assert resolve_asset_uri(tmp_path / "a.gltf", "b%20c.bin") == (tmp_path / "b c.bin").resolve()


def test_the_command_line_refuses_in_one_line_and_writes_nothing(tmp_path):
    corpus.make_fifo(tmp_path / "pipe.bin")
    cases = []
    for i, uri in enumerate(["../../../../etc/passwd", "/proc/self/environ", "/dev/zero", "../../../../dev/urandom",
                             "pipe.bin"]):
        for container in ("gltf", "glb"):
            folder = tmp_path / f"{container}{i}"
            folder.mkdir()
            mesh = corpus.external_gltf(folder, uri) if container == "gltf" else corpus.glb_with_uri(folder, uri)
            if uri == "pipe.bin":
                corpus.make_fifo(folder / "pipe.bin")
            cases.append((f"{container}:{uri}", ["unwrap", mesh, "--from-uv", "--out", folder / "out.obj"]))
    results = run_batch(cases, seconds=15)
    for name, argv in cases:
        assert_clean_error(results[name], "refused", max_seconds=10)
        assert not os.path.exists(argv[-1]), f"{name}: wrote {argv[-1]}"
