"""The batch's parts without Ray: inputs and names, the manifest's plan, the thumbnail, the summary, and the CLI's
refusal of bad arguments (exit 2, one line naming the file, before Ray starts)."""

from __future__ import annotations

import os
import socket
import struct
import zlib

import numpy as np
import pytest

from core.batch.assets import Layout, collect_inputs, input_hash, partial_files, unique_name
from core.batch.manifest import Manifest, read_manifest
from core.batch.summary import COLUMNS, csv_text, html_text
from core.batch.thumbnail import BACKGROUND, distortion_colours, png_bytes, rasterize
from core.errors import GraphSeamError
from tests.core.batch.conftest import run_cli, write_cube


def read_png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, size = 8, b"", None
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0] == zlib.crc32(kind + body)
        if kind == b"IHDR":
            size = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    w, h = size
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + 3 * w)
    assert (raw[:, 0] == 0).all()
    return raw[:, 1:].reshape(h, w, 3)


def test_thumbnail_fills_triangles_with_their_distortion_colour():
    uv = np.array([[[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]], [[1.0, 1.0], [0.6, 1.0], [1.0, 0.6]]])
    colours = distortion_colours(np.array([0.25, 4.0]), np.array([False, False]))
    img = read_png(png_bytes(rasterize(uv, colours, size=64)))
    assert tuple(img[60, 3]) == tuple(colours[0])  # lower left (v up): the shrunk face, blue
    assert tuple(img[3, 60]) == tuple(colours[1])  # upper right: the grown face, red
    assert tuple(img[32, 32]) == BACKGROUND
    assert colours[0, 2] > colours[0, 0] and colours[1, 0] > colours[1, 2]
    assert tuple(distortion_colours(np.array([1.0]), np.array([True]))[0]) == (255, 214, 0)


def test_inputs_names_and_hashes(tmp_path):
    a = write_cube(tmp_path / "x" / "body.obj")
    b = write_cube(tmp_path / "y" / "body.obj", seed=1)
    assert collect_inputs([tmp_path / "x", a, tmp_path / "y"]) == [a.resolve(), b.resolve()]
    assert input_hash(a) != input_hash(b)
    assert unique_name(a, set()) == "body" and unique_name(b, {"body"}).startswith("body-")
    with pytest.raises(GraphSeamError, match="missing.obj: file not found"):
        collect_inputs([tmp_path / "missing.obj"])
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(GraphSeamError, match="notes.txt: unsupported file type"):
        collect_inputs([tmp_path / "notes.txt"])


def test_the_plan_skips_what_is_done_and_redoes_what_changed(tmp_path):
    out = tmp_path / "out"
    layout = Layout(out)
    layout.prepare()
    a, b = write_cube(tmp_path / "a.obj"), write_cube(tmp_path / "b.obj", seed=1)
    inputs = [(a, "h1"), (b, "h2")]
    with Manifest(layout.manifest) as m:
        plan = m.plan(inputs, "s", out)
        assert [x.name for x in plan.todo] == ["a", "b"] and plan.names == ["a", "b"]
        for rel in layout.outputs("a").values():
            (out / rel).write_bytes(b"x")
        m.record_done("a", {"worker": "h:1", "seconds": {"load": 0.1}, "report": {"shells": 2}},
                      layout.outputs("a"), 0.5)
        m.record_failed("b", "b.obj: broken", None, 0.1)
        plan = m.plan(inputs, "s", out)
        assert plan.todo == [] and plan.done == ["a"] and plan.failed == ["b"]
        assert [x.name for x in m.plan(inputs, "s", out, retry_failed=True).todo] == ["b"]
        assert [x.name for x in m.plan([(a, "h1-changed"), (b, "h2")], "s", out).todo] == ["a"]
        assert [x.name for x in m.plan(inputs, "other settings", out).todo] == ["a", "b"]
        with pytest.raises(GraphSeamError, match="another batch is running"):
            Manifest(layout.manifest)
    rows = {r["name"]: r for r in read_manifest(layout.manifest)}
    assert rows["a"]["writes"] == 0 and rows["b"]["error"] == "b.obj: broken"


def test_summary_csv_and_html_list_every_asset(tmp_path):
    layout = Layout(tmp_path)
    rows = [{"name": "a<b", "status": "done", "input": "/x/a.obj", "attempts": 1, "wall_s": 1.5, "peak_rss_mb": 400.0,
             "error": None, "outputs": layout.outputs("a<b"),
             "report": {"faces": 12, "shells": 2, "flips": 0, "area_distortion": 0.01,
                        "against_labels": {"f1": 0.9}}},
            {"name": "c", "status": "failed", "input": "/x/c.obj", "attempts": 2, "wall_s": 0.1, "peak_rss_mb": None,
             "error": "/x/c.obj: no faces", "outputs": None, "report": None}]
    text = csv_text(rows)
    assert text.splitlines()[0] == ",".join(COLUMNS) and "/x/c.obj: no faces" in text and "0.9" in text
    doc = {"batch": {"assets": 2, "done": 1, "failed": 1, "skipped_done": 0, "skipped_failed": 0,
                     "model": "m", "format": "obj", "seconds": 1.0}}
    page = html_text(rows, doc, layout)
    assert "a&lt;b" in page and 'src="thumbs/a&lt;b.png"' in page and "/x/c.obj: no faces" in page
    assert page.count("<tr class=") == 2 and "addEventListener('click'" in page


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens once it is closed


def test_bad_arguments_are_one_line_and_exit_2(tmp_path, model_dir):
    cube = write_cube(tmp_path / "a.obj")
    cases = [([tmp_path / "nope.obj", "--model", model_dir], "nope.obj: file not found"),
             ([cube, "--model", tmp_path / "no_model"], "no_model: model folder not found"),
             ([cube, "--model", model_dir, "--workers", "0"], "--workers must be"),
             ([cube, "--model", model_dir, "--address", f"127.0.0.1:{_closed_port()}"], "no Ray cluster there")]
    for args, message in cases:
        proc = run_cli("batch", *args, "--out", tmp_path / "out", timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert message in proc.stderr and "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
    assert partial_files(tmp_path) == []


def test_a_worker_holds_its_solvers_to_its_threads(monkeypatch, tmp_path):
    """A batch worker of one CPU: PARDISO (which otherwise factors on every core), numpy's OpenBLAS and the
    environment for libraries loaded later all get its one thread; the shipped model predicts without torch."""
    from core.batch.worker import THREAD_VARIABLES, AssetWorker
    from core.learn import blas_threads
    from core.learn.infer import is_numpy_model
    from core.resources import bundled_model_dir
    from core.uv import sparse_solve

    monkeypatch.setattr(sparse_solve, "PARDISO_THREADS", 2)
    for var in THREAD_VARIABLES:
        monkeypatch.setenv(var, "2")  # restored after the test, whatever the worker sets
    before = blas_threads.current()
    try:
        worker = AssetWorker(bundled_model_dir(), {"threads": 1})
        assert sparse_solve.PARDISO_THREADS == 1
        assert all(os.environ[var] == "1" for var in THREAD_VARIABLES)
        assert blas_threads.current() in (None, 1)
        assert is_numpy_model(worker.model)
    finally:
        if before is not None:
            blas_threads.limit(before)


def test_a_result_that_ran_past_the_timeout_counts_as_timed_out(tmp_path):
    """A task that returns before the driver's next look (a fast worker, a tiny limit) is still past the limit by
    its own clock: failed with the timeout's message, never done, and no map written."""
    from collections import deque
    from types import SimpleNamespace

    from core.batch.manifest import Asset
    from core.batch.runner import BatchOptions
    from core.batch.scheduler import Scheduler, _Slot

    class FakeRay:
        exceptions = SimpleNamespace(RayError=RuntimeError)

        @staticmethod
        def get(ref):
            return ref

    recorded = {}
    manifest = SimpleNamespace(record_done=lambda *a: recorded.setdefault("done", a),
                               record_failed=lambda *a: recorded.setdefault("failed", a))
    scheduler = object.__new__(Scheduler)
    scheduler.ray, scheduler.manifest = FakeRay(), manifest
    scheduler.layout = Layout(tmp_path / "out", "obj")
    scheduler.options = BatchOptions(model=tmp_path, out=tmp_path / "out", timeout_s=0.5, retries=0)
    asset = Asset(name="cube", input=str(tmp_path / "cube.obj"), input_hash="h")
    for task_s, status in [(0.7, "failed"), (0.2, "done")]:
        recorded.clear()
        result = {"status": "done", "error": None, "seconds": {"task": task_s},
                  "files": {"map": b"o\n", "thumbnail": b""}, "report": {}}
        slot = _Slot(actor=None, job={"name": "cube", "input": asset.input, "attempt": 1, "asset": asset},
                     ref=result)
        counts = {"done": 0, "failed": 0, "retried": 0, "timed_out": 0, "workers_lost": 0}
        assert scheduler._finished(slot, deque(), counts) == 1
        assert list(recorded) == [status] and counts[status] == 1
        assert counts["timed_out"] == (status == "failed")
        if status == "failed":
            assert "cube.obj: timed out after 0.5 s" in recorded["failed"][1]
            assert not (tmp_path / "out" / "maps" / "cube.obj").exists()
