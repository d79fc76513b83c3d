"""Atomic file writes: write to a temporary file beside the target, fsync, then rename over it.

A crash mid-write leaves either the old file or the new one, never half of either; what a ``kill -9`` can leave
behind is a hidden temporary file ``.<name>.<random>.tmp``, a suffix no mesh reader accepts and a name folder
scans skip. Any other failure removes the temporary file. A link to a file is written through (the link stays); a
device or a FIFO is never replaced. Every ``OSError`` (a read-only or full disk, a folder
without write permission, a parent that is a file) becomes one :class:`WriteError` naming the target and the
reason. The new file gets the mode an ordinary ``open`` would give it (``0o666`` less the umask), or keeps the mode
of the file it replaces. :func:`write_together` makes several writes one: all of them land, or none.
"""

from __future__ import annotations

import errno as errnos
import json
import os
import secrets
import stat
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

from core.errors import GraphSeamError

TEMP_SUFFIX = ".tmp"
"""Suffix of every temporary file (no reader accepts it)."""

_local = threading.local()


class WriteError(GraphSeamError, OSError):
    """A file that could not be written: ``"<path>: cannot write (<reason>)"``. Also an ``OSError``."""

    def __init__(self, path, reason: str, code: int | None = None):
        GraphSeamError.__init__(self, f"{path}: cannot write ({reason})")
        self.path = str(path)
        self.reason = reason
        self.errno = code
        self.filename = str(path)

    def __str__(self) -> str:
        return f"{self.path}: cannot write ({self.reason})"


def _reason(exc: OSError, path: Path) -> str:
    text = exc.strerror or str(exc) or type(exc).__name__
    where = exc.filename
    if isinstance(exc, FileExistsError) and where and Path(where) != path:
        return f"{where} is a file, not a folder"
    if where and Path(str(where)) not in (path, path.parent) and not Path(str(where)).name.startswith("."):
        return f"{text}: {where}"
    return text


def write_error(path, exc: OSError) -> WriteError:
    """The :class:`WriteError` for ``exc`` raised while writing ``path``."""
    if isinstance(exc, WriteError):
        return exc
    return WriteError(path, _reason(exc, Path(path)), exc.errno)


def umask() -> int:
    """The process's umask (read without changing it where the system tells it)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode(path: Path) -> int:
    """The permission bits ``path`` should get: those of the file it replaces, else ``0o666`` less the umask."""
    try:
        st = os.stat(path)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    return 0o666 & ~umask()


def _remove(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _fsync(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(path) -> None:
    """Best effort: make a rename durable (some systems cannot open or sync a folder; the data is synced)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _make_temp(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir():
        raise IsADirectoryError(errnos.EISDIR, "it is a folder", str(path))
    if path.exists() and not path.is_file():  # a device or a FIFO is never replaced by a file
        raise OSError(errnos.EINVAL, "it is not a regular file", str(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    os.close(fd)
    return Path(tmp)


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on any error it is removed and an
    ``OSError`` becomes a :class:`WriteError`. ``suffix`` is accepted for compatibility: temporary files always end
    in :data:`TEMP_SUFFIX`. Inside :func:`write_together` the replacement waits for the group."""
    path = Path(path)
    if path.is_symlink() and path.is_file():
        path = path.resolve()  # write through a link to a file: the link stays, its target gets the new content
    try:
        tmp = _make_temp(path)
    except OSError as exc:
        raise write_error(path, exc) from None
    try:
        yield tmp
        os.chmod(tmp, new_file_mode(path))  # mkstemp makes it private; written, it gets the target's mode
        _fsync(tmp)
        group = getattr(_local, "group", None)
        if group is not None:
            group.append((tmp, path))
            return
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    except BaseException as exc:
        _remove(tmp)
        if isinstance(exc, OSError):
            raise write_error(path, exc) from None
        raise


def _backup(path: Path) -> Path | None:
    """A hard link to the file ``path`` (to restore it if a later rename of the group fails), or None."""
    if not path.is_file():
        return None
    for _ in range(10):
        backup = path.with_name(f".{path.name}.{secrets.token_hex(4)}.bak{TEMP_SUFFIX}")
        try:
            os.link(path, backup)
            return backup
        except FileExistsError:
            continue
        except OSError:
            return None
    return None


def _commit(pending: list[tuple[Path, Path]]) -> None:
    done: list[tuple[Path, Path | None]] = []
    try:
        for tmp, path in pending:
            backup = _backup(path)
            try:
                os.replace(tmp, path)
            except OSError as exc:
                if backup is not None:
                    _remove(backup)
                raise write_error(path, exc) from None
            done.append((path, backup))
    except BaseException:
        for path, backup in reversed(done):
            if backup is not None:
                os.replace(backup, path)
            else:
                _remove(path)
        for tmp, _ in pending:
            _remove(tmp)
        raise
    for path, backup in done:
        if backup is not None:
            _remove(backup)
    for directory in {path.parent for _, path in pending}:
        _fsync_folder(directory)


@contextmanager
def write_together():
    """Every :func:`atomic_path` write inside the block lands when the block ends without an error, and none
    does otherwise (a file replaced before a later rename failed is put back). Nested blocks join the outer one."""
    if getattr(_local, "group", None) is not None:
        yield
        return
    pending: list[tuple[Path, Path]] = []
    _local.group = pending
    try:
        yield
    except BaseException:
        for tmp, _ in pending:
            _remove(tmp)
        raise
    finally:
        _local.group = None
    _commit(pending)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")
