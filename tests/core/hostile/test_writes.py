"""Classes 5, 7 and 8: writes fail cleanly and leave nothing behind; an interrupted write leaves only a hidden
``.tmp`` file that no loader and no folder scan takes; new files follow the umask, replaced files keep their mode.

The disk failures are real where the machine allows: a read-only tmpfs and a full one (mounted here when the tests
run as root with mount rights), a folder without write permission and a file-size limit (``RLIMIT_FSIZE``, so a
write fails with EFBIG) in a subprocess that dropped to an unprivileged user with ``os.setuid`` (after loading its
modules: the interpreter lives in root's home here); ENOSPC itself is also raised by a
patched writer in-process, so the cleanup is checked on every machine.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pytest

from core.errors import GraphSeamError, MeshError
from core.io import find_mesh_files, load_mesh
from core.io.atomic import WriteError, atomic_path, atomic_write_text, write_together
from tests.core.hostile import corpus
from tests.core.hostile.harness import ROOT, assert_clean_error, child_env, run_batch

NOBODY = 65534


@contextmanager
def tmpfs(path: Path, options: str):
    """A tmpfs mounted at ``path`` (None when this machine does not allow it)."""
    path.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    if done.returncode:
        yield None
        return
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _fill(folder: Path) -> None:
    with open(folder / "filler", "wb") as fh:
        try:
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
        except OSError:
            pass


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_disk_failures_on_mounted_file_systems(tmp_path):
    mesh = corpus.labelled_obj(tmp_path)
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir.obj").mkdir()
    with tmpfs(tmp_path / "ro", "size=1m,ro") as ro, tmpfs(tmp_path / "full", "size=256k") as full:
        if ro is None or full is None:
            pytest.skip("mounting a tmpfs is not allowed here (the unprivileged and in-process cases still run)")
        _fill(full)
        out = tmp_path / "out.obj"
        cases = {
            "read-only": (["--out", ro / "out.obj"], "Read-only file system"),
            "full": (["--out", full / "out.obj"], "No space left on device"),
            "proc": (["--out", "/proc/x.obj"], "/proc/x.obj: cannot write"),
            "under-a-file": (["--out", tmp_path / "file" / "out.obj"], "is a file, not a folder"),
            "a-folder": (["--out", tmp_path / "dir.obj"], "it is a folder"),
            "report-read-only": (["--out", out, "--report", ro / "r.json"], "Read-only file system"),
            "report-full": (["--out", out, "--report", full / "r.json"], "No space left on device"),
            "report-under-a-file": (["--out", out, "--report", tmp_path / "file" / "r.json"], "not a folder"),
        }
        results = run_batch([(name, ["unwrap", mesh, "--from-uv", *argv]) for name, (argv, _) in cases.items()])
        for name, (_, fragment) in cases.items():
            assert_clean_error(results[name], "cannot write", fragment)
        assert not out.exists(), "the mesh was written although its report could not be"
        assert _listing(full) == ["filler"] and _listing(ro) == []
        assert _listing(tmp_path) == ["dir.obj", "file", "full", "grid.obj", "ro"]


def test_unprivileged_failures_permission_and_file_size(tmp_path):
    shared = Path(tempfile.mkdtemp(prefix="graphseam-hostile-"))
    try:
        os.chmod(shared, 0o755)
        mesh = corpus.labelled_obj(shared, n=8)
        (shared / "locked").mkdir(mode=0o755)
        (shared / "open").mkdir()
        os.chmod(shared / "open", 0o777)
        user = NOBODY if os.geteuid() == 0 else None
        if user is None:
            os.chmod(shared / "locked", 0o555)
        cases = [("warm-up", ["unwrap", mesh, "--from-uv", "--out", shared / "warm.obj"]),
                 ("no-permission", ["unwrap", mesh, "--from-uv", "--out", shared / "locked" / "out.obj"]),
                 ("file-too-large", ["unwrap", mesh, "--from-uv", "--out", shared / "open" / "out.obj"])]
        results = run_batch(cases, drop_before="no-permission", user=user, file_size=4096, cwd=shared)
        assert results["warm-up"]["rc"] == 0, results["warm-up"]["stderr"]
        assert_clean_error(results["no-permission"], "locked/out.obj: cannot write (Permission denied)")
        assert_clean_error(results["file-too-large"], "open/out.obj: cannot write (File too large)")
        assert _listing(shared / "locked") == [] and _listing(shared / "open") == []
    finally:
        shutil.rmtree(shared, ignore_errors=True)


def test_enospc_mid_write_removes_the_temporary_file(tmp_path, monkeypatch):
    target = tmp_path / "out.obj"
    target.write_text("old")

    def full(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", full)
    with pytest.raises(WriteError, match=r"out\.obj: cannot write \(No space left on device\)") as err:
        atomic_write_text(target, "new")
    assert isinstance(err.value, GraphSeamError) and isinstance(err.value, OSError)
    monkeypatch.undo()
    assert target.read_text() == "old" and _listing(tmp_path) == ["out.obj"]
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "other.obj"):
            raise RuntimeError("the writer failed")
    assert _listing(tmp_path) == ["out.obj"]


def test_writes_together_land_together_or_not_at_all(tmp_path, monkeypatch):
    a, b = tmp_path / "a.obj", tmp_path / "b.json"
    a.write_text("old a")
    real = os.replace
    calls = []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "Input/output error")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", second_fails)
    with pytest.raises(WriteError, match=r"b\.json: cannot write \(Input/output error\)"):
        with write_together():
            atomic_write_text(a, "new a")
            atomic_write_text(b, "new b")
    monkeypatch.undo()
    assert a.read_text() == "old a" and not b.exists() and _listing(tmp_path) == ["a.obj"]
    with write_together():
        atomic_write_text(a, "new a")
        atomic_write_text(b, "new b")
        assert a.read_text() == "old a"  # nothing lands before the block ends
    assert a.read_text() == "new a" and b.read_text() == "new b"


def test_modes_follow_the_umask_and_a_replaced_file_keeps_its_mode(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write_text(tmp_path / "new.obj", "x")
        assert (tmp_path / "new.obj").stat().st_mode & 0o777 == 0o640
        keep = tmp_path / "keep.obj"
        keep.write_text("x")
        os.chmod(keep, 0o604)
        atomic_write_text(keep, "y")
        assert keep.stat().st_mode & 0o777 == 0o604 and keep.read_text() == "y"
    finally:
        os.umask(old)
    os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "wide.obj", "x")
        assert (tmp_path / "wide.obj").stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(old)


KILLED_WRITER = r"""
import os, sys, time
sys.path.insert(0, sys.argv[1])
from core.io.obj import write_obj
from tests.core.hostile.corpus import seam_grid
real = os.fsync
def stall(fd):
    print("written", flush=True)  # the data is in the temporary file, the rename has not happened
    time.sleep(120)
os.fsync = stall
write_obj(sys.argv[2], seam_grid(12))
"""


def test_kill_9_mid_write_leaves_a_hidden_tmp_that_nothing_loads(tmp_path, capsys, model_dir):
    data = tmp_path / "data"
    data.mkdir()
    mesh = corpus.labelled_obj(data)
    target = data / "out.obj"
    target.write_text("the previous file\n")
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(ROOT), str(target)], stdout=subprocess.PIPE,
                            text=True, env=child_env())
    try:
        assert proc.stdout.readline().strip() == "written"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    left = [p for p in data.iterdir() if p.name not in ("grid.obj", "out.obj")]
    assert len(left) == 1 and left[0].name.startswith(".out.obj.") and left[0].name.endswith(".tmp")
    assert target.read_text() == "the previous file\n"
    (data / ".old.obj.l5uczq17.obj").write_text(left[0].read_text())  # what older versions left behind
    assert find_mesh_files([data]) == [mesh, target]
    with pytest.raises(MeshError, match="unsupported file type '.tmp'"):
        load_mesh(left[0])
    from core.cli import main

    target.unlink()
    capsys.readouterr()
    assert main(["--quiet", "eval", "--model", str(model_dir), str(data)]) == 0  # the scan takes grid.obj alone
    out = capsys.readouterr().out
    assert "grid.obj" in out and ".tmp" not in out and ".old" not in out


def test_links_are_written_through_and_fifos_never_replaced(tmp_path):
    (tmp_path / "real.json").write_text("old")
    (tmp_path / "link.json").symlink_to(tmp_path / "real.json")
    atomic_write_text(tmp_path / "link.json", "new")
    assert (tmp_path / "link.json").is_symlink() and (tmp_path / "real.json").read_text() == "new"
    fifo = corpus.make_fifo(tmp_path / "pipe.json")
    with pytest.raises(WriteError, match=r"pipe\.json: cannot write \(it is not a regular file\)"):
        atomic_write_text(fifo, "x")
    assert fifo.is_fifo() and _listing(tmp_path) == ["link.json", "pipe.json", "real.json"]
