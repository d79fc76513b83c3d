"""OBJ text as real exporters write it, and the line-by-line reference parser.

:func:`prepare_text` turns a file's bytes into logical lines: a UTF-8 byte order mark is dropped, ``\\r\\n`` and
``\\r`` end lines, ``#`` starts a comment anywhere on a line (also after ``f`` or ``v`` data), a ``\\`` at the end
of a line continues it on the next, and leading blanks are ignored. Error messages keep naming the physical line.

:func:`parse_lines` reads those lines one by one; it is the reference for :mod:`core.io.obj_fast` (which must
give the same :class:`ObjDocument`, and hands over to it for anything unusual) and the one place that words the
errors: each names the line, and any token it echoes is cut short (:func:`echo`), so a hostile file cannot make a
huge message.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from core.errors import MeshError

BOM = b"\xef\xbb\xbf"
_COMMENT = re.compile(rb"#[^\n]*")
_CONTINUATION = re.compile(rb"\\[ \t]*(?:\n|\Z)")
_LEADING = re.compile(rb"(?m)^[ \t\x0b\x0c]+")
ECHO_CHARS = 24
"""The most characters of a file's token an error message repeats."""
MAX_INDEX_DIGITS = 18
"""Longer index tokens are out of range for any file (and never parsed: no time or memory spent on them)."""


def echo(token: str | bytes, limit: int = ECHO_CHARS) -> str:
    """``token`` as an error message shows it: its repr, cut to ``limit`` characters with the full length noted."""
    if isinstance(token, bytes):
        token = token.decode("utf-8", errors="replace")
    if len(token) <= limit:
        return repr(token)
    return f"{token[:limit]!r}... ({len(token)} characters)"


class ObjText:
    """Prepared OBJ text: ``data`` (bytes whose ``\\n``-separated lines are the logical lines) and the physical
    line number of each logical line (:meth:`line_number`)."""

    def __init__(self, data: bytes, continued: np.ndarray | None = None):
        self.data = data
        self.continued = continued
        """Logical index of each line that was continued onto the next one (sorted); None when there were none."""

    def line_number(self, index: int) -> int:
        """1-based physical line where logical line ``index`` (0-based) starts."""
        if self.continued is None:
            return index + 1
        return index + 1 + int(np.searchsorted(self.continued, index, side="left"))


def prepare_text(raw: bytes) -> ObjText:
    """Logical OBJ lines from a file's bytes (see the module docstring). Whole-line comments and leading blanks
    stay (both parsers skip them); comments after data, or anywhere in a file with continuations, are cut."""
    if raw.startswith(BOM):
        raw = raw[len(BOM):]
    if b"\r" in raw:
        raw = raw.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    backslash = b"\\" in raw
    if b"#" in raw and (backslash or _comment_after_data(raw)):
        raw = _strip_comments(raw)
    continued = None
    if backslash:
        raw, continued = _join_continuations(raw)
    return ObjText(raw, continued)


def strip_indent(data: bytes) -> bytes:
    """``data`` without blanks at the start of its lines."""
    return _LEADING.sub(b"", data)


def _comment_after_data(raw: bytes) -> bool:
    """Whether some ``#`` does not start its line."""
    if raw.count(b"#") > 10000:
        arr = np.frombuffer(raw, dtype=np.uint8)
        at = np.flatnonzero(arr == 35)
        return bool(((at > 0) & (arr[np.maximum(at - 1, 0)] != 10)).any())
    at = raw.find(b"#")
    while at >= 0:
        if at > 0 and raw[at - 1] != 10:
            return True
        at = raw.find(b"#", at + 1)
    return False


def _strip_comments(raw: bytes) -> bytes:
    """``raw`` without its comments (``#`` to the end of the line, the line end kept)."""
    if raw.count(b"#") > 10000:
        return _COMMENT.sub(b"", raw)
    pieces, pos = [], 0
    while (hash_at := raw.find(b"#", pos)) >= 0:
        pieces.append(raw[pos:hash_at])
        pos = raw.find(b"\n", hash_at)
        if pos < 0:
            pos = len(raw)
    pieces.append(raw[pos:])
    return b"".join(pieces)


def _join_continuations(raw: bytes) -> tuple[bytes, np.ndarray | None]:
    """Join each line ending in ``\\`` with the next; also returns the logical index of each joined line."""
    matches = list(_CONTINUATION.finditer(raw))
    if not matches:
        return raw, None
    logical, newlines, pos = [], 0, 0
    for k, m in enumerate(matches):
        newlines += raw.count(b"\n", pos, m.start())
        logical.append(newlines - k)
        newlines += m.group().endswith(b"\n")
        pos = m.end()
    return _CONTINUATION.sub(b" ", raw), np.asarray(logical, dtype=np.int64)


class ObjDocument:
    """What the parsers collect: positions ``(n,3)``, texture coordinates ``(t,2)``, polygons as flat corner
    arrays (``corner_v`` and ``corner_t`` 0-based, ``corner_t`` -1 where a corner has no ``vt``; polygon ``p`` is
    corners ``poly_start[p]:poly_start[p+1]``), each polygon's group, and the group names in order of appearance."""

    def __init__(self, positions, texcoords, corner_v, corner_t, poly_start, poly_group, group_names):
        self.positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        self.texcoords = np.asarray(texcoords, dtype=np.float64).reshape(-1, 2)
        self.corner_v = np.asarray(corner_v, dtype=np.int64)
        self.corner_t = np.asarray(corner_t, dtype=np.int64)
        self.poly_start = np.asarray(poly_start, dtype=np.int64)
        self.poly_group = np.asarray(poly_group, dtype=np.int32)
        self.group_names = list(group_names)

    @property
    def n_polygons(self) -> int:
        return len(self.poly_start) - 1


class _Collector:
    """The growing lists of :func:`parse_lines`."""

    def __init__(self):
        self.positions: list[tuple[float, float, float]] = []
        self.texcoords: list[tuple[float, float]] = []
        self.corner_v: list[int] = []
        self.corner_t: list[int] = []
        self.poly_start = [0]
        self.poly_group: list[int] = []
        self.group_names: list[str] = []
        self.group_index: dict[str, int] = {}
        self.current_group = -1

    def set_group(self, name: str) -> None:
        if name not in self.group_index:
            self.group_index[name] = len(self.group_names)
            self.group_names.append(name)
        self.current_group = self.group_index[name]

    def document(self) -> ObjDocument:
        return ObjDocument(self.positions, self.texcoords, self.corner_v, self.corner_t, self.poly_start,
                           self.poly_group, self.group_names)


def group_name(parts: list[bytes]) -> str:
    """The name a ``g`` or ``o`` line (split on whitespace) gives its group."""
    return b" ".join(parts[1:]).decode("utf-8", errors="replace") or "default"


def parse_lines(path: Path, text: ObjText) -> ObjDocument:
    """The ``v``, ``vt``, ``f``, ``g`` and ``o`` lines of ``text`` (``o`` only names groups before the file's first
    ``g``); other short tags are skipped, anything that is not OBJ syntax is an error naming its line."""
    doc = _Collector()
    saw_g = False
    for index, line in enumerate(text.data.split(b"\n")):
        parts = line.split()
        if not parts or line[:1] == b"#":
            continue
        tag = parts[0]
        if tag == b"v":
            try:
                doc.positions.append((float(parts[1]), float(parts[2]), float(parts[3])))
            except (ValueError, IndexError):
                raise MeshError(path, f"line {text.line_number(index)}: malformed vertex {_shown(line, 60)}") from None
        elif tag == b"vt":
            try:
                doc.texcoords.append((float(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0))
            except (ValueError, IndexError):
                raise MeshError(path, f"line {text.line_number(index)}: malformed texture coordinate "
                                      f"{_shown(line, 60)}") from None
        elif tag == b"f":
            _parse_face(path, text.line_number(index), parts, doc)
        elif tag == b"g":
            saw_g = True
            doc.set_group(group_name(parts))
        elif tag == b"o" and not saw_g:
            doc.set_group(group_name(parts))
        elif len(tag) > 12 or not tag.decode("utf-8", errors="replace").isprintable():
            raise MeshError(path, f"line {text.line_number(index)}: not OBJ syntax ({_shown(line, 40)})")
    return doc.document()


def _shown(line: bytes, limit: int) -> str:
    return repr(line.decode("utf-8", errors="replace").strip()[:limit])


def _parse_face(path: Path, lineno: int, parts: list[bytes], doc: _Collector) -> None:
    """Add the polygon of one ``f`` line (``parts`` split on whitespace) to ``doc``."""
    if len(parts) < 4:
        raise MeshError(path, f"line {lineno}: a face needs at least 3 vertices")
    vs, ts = [], []
    for tok in parts[1:]:
        fields = tok.split(b"/")
        vs.append(parse_index(fields[0], len(doc.positions), path, lineno, "vertex"))
        if len(fields) > 1 and fields[1]:
            ts.append(parse_index(fields[1], len(doc.texcoords), path, lineno, "texture coordinate"))
    if doc.current_group < 0:
        doc.set_group("default")
    doc.corner_v += vs
    doc.corner_t += ts if len(ts) == len(vs) else [-1] * len(vs)
    doc.poly_start.append(len(doc.corner_v))
    doc.poly_group.append(doc.current_group)


def parse_index(token: bytes, count: int, path, lineno: int, what: str) -> int:
    """The 0-based index an OBJ index token names among ``count`` entries so far (negative: counted back)."""
    digits = token.lstrip(b"+-")
    if len(digits.lstrip(b"0")) > MAX_INDEX_DIGITS and digits.isdigit():
        raise MeshError(path, f"line {lineno}: {what} index {echo(token)} out of range (the file has {count} so far)")
    try:
        i = int(token)
    except ValueError:
        raise MeshError(path, f"line {lineno}: bad {what} index {echo(token)}") from None
    if i > 0:
        i -= 1
    elif i < 0:
        i += count
    else:
        raise MeshError(path, f"line {lineno}: {what} index 0 is invalid (OBJ indices start at 1)")
    if not 0 <= i < count:
        raise MeshError(path, f"line {lineno}: {what} index {token.decode()} out of range "
                              f"(the file has {count} so far)")
    return i
