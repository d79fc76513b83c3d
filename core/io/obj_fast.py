"""The vectorized OBJ parser: numpy over the whole text instead of a Python loop over its lines.

Lines are classified by their first bytes; the ``v``, ``vt`` and ``f`` lines are each parsed as one block of text
(``numpy.fromstring``), and every line's token count, every corner's ``v/vt/vn`` layout and every index's range
("so far", as OBJ counts) are checked with array operations. Anything this parser does not handle exactly like
:func:`core.io.obj_text.parse_lines` (a malformed line, an index out of range, ``nan`` or an exotic number
spelling, an unknown tag) raises :class:`NotFast`, and the caller parses the file line by line instead, which
gives the same document or the error message naming the line. So the two always agree (tests/core/io check it).
"""

from __future__ import annotations

import numpy as np

from core.io.obj_text import ObjDocument, ObjText, group_name, strip_indent


class NotFast(Exception):
    """This text needs the line-by-line parser (:func:`core.io.obj_text.parse_lines`)."""


def _table(chars: bytes) -> np.ndarray:
    out = np.zeros(256, dtype=bool)
    out[np.frombuffer(chars, dtype=np.uint8)] = True
    return out


_SEP = _table(b" \t\n\r\x0b\x0c")
_FLOAT_CHARS = b"0123456789.+-eE \t\n"
_INDEX_CHARS = b"0123456789+-/ \t\n"
_V, _VT, _F, _SKIP, _OTHER = 1, 2, 3, 4, 5


def parse_fast(text: ObjText) -> ObjDocument:
    """The document :func:`core.io.obj_text.parse_lines` would give for ``text``, or :class:`NotFast`."""
    data = text.data
    arr = np.frombuffer(data, dtype=np.uint8)
    size = len(data)
    newlines = np.flatnonzero(arr == 10)
    starts = np.r_[0, newlines + 1]
    ends = np.r_[newlines, size]
    kind, indented = _line_kinds(arr, starts, ends)
    if indented:
        return parse_fast(ObjText(strip_indent(data), text.continued))
    lines = {k: np.flatnonzero(kind == k) for k in (_V, _VT, _F)}
    events = _group_events(data, starts, ends, np.flatnonzero(kind == _OTHER))
    blanked = np.frombuffer(data, dtype=np.uint8).copy()
    blanked[starts[lines[_V]]] = 32
    blanked[starts[lines[_F]]] = 32
    blanked[starts[lines[_VT]]] = 32
    blanked[starts[lines[_VT]] + 1] = 32
    positions = _vertex_rows(_block(blanked, starts, ends, lines[_V]), len(lines[_V]), 3, 3)
    texcoords = _vertex_rows(_block(blanked, starts, ends, lines[_VT]), len(lines[_VT]), 1, 2)
    corner_v, corner_t, has_t, counts = _faces(_block(blanked, starts, ends, lines[_F]), len(lines[_F]))
    f_lines = lines[_F]
    corner_v = _resolve(corner_v, np.repeat(np.searchsorted(lines[_V], f_lines), counts))
    n_t = np.repeat(np.searchsorted(lines[_VT], f_lines), counts)
    corner_t[has_t] = _resolve(corner_t[has_t], n_t[has_t])
    corner_t[~has_t] = -1
    poly_start = np.r_[0, np.cumsum(counts)]
    if len(counts):
        whole = np.logical_and.reduceat(has_t, poly_start[:-1])
        corner_t = np.where(np.repeat(whole, counts), corner_t, -1)
    poly_group, group_names = _face_groups(events, f_lines)
    return ObjDocument(positions, texcoords, corner_v, corner_t, poly_start, poly_group, group_names)


def _line_kinds(arr: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, bool]:
    """Per line: 0 blank or comment, ``_V``, ``_VT``, ``_F``, ``_SKIP`` (``vn``) or ``_OTHER`` (read in Python);
    and whether some line starts with blanks."""
    length = ends - starts
    last = max(len(arr) - 1, 0)

    def byte(k):
        return np.where(length > k, arr[np.minimum(starts + k, last)] if len(arr) else 10, 10)

    b0, b1, b2 = byte(0), byte(1), byte(2)
    end1, end2 = _SEP[b1], _SEP[b2]
    kind = np.full(len(starts), _OTHER, dtype=np.int8)
    kind[(b0 == 10) | (b0 == 35)] = 0
    kind[(b0 == 118) & end1] = _V
    kind[(b0 == 118) & (b1 == 116) & end2] = _VT
    kind[(b0 == 118) & (b1 == 110) & end2] = _SKIP
    kind[(b0 == 102) & end1] = _F
    return kind, bool(((b0 == 32) | (b0 == 9)).any())


def _group_events(data: bytes, starts: np.ndarray, ends: np.ndarray, other: np.ndarray) -> list[tuple[int, str]]:
    """``(line, group name)`` of every ``g`` line, and of the ``o`` lines before the first ``g``; the other lines
    here must be short printable tags that OBJ readers skip (``vn``, ``s``, ``usemtl``, ...)."""
    events, saw_g = [], False
    for i, s, e in zip(other.tolist(), starts[other].tolist(), ends[other].tolist()):
        parts = data[s:e].split()
        if not parts:
            continue
        tag = parts[0]
        if tag == b"g":
            saw_g = True
            events.append((i, group_name(parts)))
        elif tag == b"o":
            if not saw_g:
                events.append((i, group_name(parts)))
        elif tag in (b"v", b"vt", b"f") or len(tag) > 12 or not tag.decode("utf-8", "replace").isprintable():
            raise NotFast
    return events


def _block(arr: np.ndarray, starts: np.ndarray, ends: np.ndarray, lines: np.ndarray) -> bytes:
    """The text of ``lines`` (sorted line numbers), one per ``\\n``-separated line: runs of consecutive lines are
    cut from ``arr`` in one slice each."""
    if len(lines) == 0:
        return b""
    cut = np.flatnonzero(np.diff(lines) != 1) + 1
    first = lines[np.r_[0, cut]]
    last = lines[np.r_[cut - 1, len(lines) - 1]]
    return b"\n".join(arr[s:e].tobytes() for s, e in zip(starts[first].tolist(), ends[last].tolist()))


def _tokens_per_line(block: bytes, buf: np.ndarray, n_lines: int, allowed: bytes):
    """``(token count of each line, byte offset where each token begins, and where it ends)`` of a block;
    :class:`NotFast` for bytes not ``allowed`` (so the only blanks left are spaces, tabs and line ends)."""
    if block.translate(None, allowed):
        raise NotFast
    blank = buf <= 32
    filled = ~blank
    begins = np.flatnonzero(filled[1:] & blank[:-1]) + 1
    if len(buf) and filled[0]:
        begins = np.r_[0, begins]
    ends = np.flatnonzero(filled[:-1] & blank[1:]) + 1
    if len(buf) and filled[-1]:
        ends = np.r_[ends, len(buf)]
    newline = np.flatnonzero(buf == 10)
    per_line = len(begins) // max(n_lines, 1)
    if per_line and len(begins) == per_line * n_lines and (begins[per_line::per_line] > newline).all() \
            and (begins[per_line - 1:-1:per_line] < newline).all():
        # The same count on every line: the first token of each line follows its line end.
        return np.full(n_lines, per_line), begins, ends
    return np.bincount(np.searchsorted(newline, begins), minlength=n_lines), begins, ends


def _numbers(block: bytes, dtype) -> np.ndarray:
    try:
        return np.fromstring(block, dtype=dtype, sep=" ")
    except ValueError:
        raise NotFast from None


_POW10 = 10.0 ** np.arange(23)


def _decimals(block: bytes, buf: np.ndarray, begins: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The numbers of a block. Plain decimals (no exponent, at most 15 digits) are read as integers with the
    point taken out and divided by 10 to the number of digits after it: the same correctly rounded doubles as
    a float parser gives, several times faster. Anything else goes to numpy's float parser."""
    if b"e" in block or b"E" in block:
        return _numbers(block, np.float64)
    dots = np.flatnonzero(buf == 46)
    if len(dots) == len(begins) and (dots > begins).all() and (dots < ends).all():
        frac = ends - dots - 1
    else:
        token = np.searchsorted(begins, dots, side="right") - 1
        if (token[1:] == token[:-1]).any():
            return _numbers(block, np.float64)
        frac = np.zeros(len(begins), dtype=np.int64)
        frac[token] = ends[token] - dots - 1
    try:
        ints = np.fromstring(block.replace(b".", b""), dtype=np.int64, sep=" ")
    except ValueError:
        return _numbers(block, np.float64)
    if len(ints) != len(begins) or (len(ints) and (ints.max() >= 2 ** 53 or ints.min() <= -2 ** 53)):
        return _numbers(block, np.float64)
    if len(frac) and (frac.min() < 0 or frac.max() >= len(_POW10)):
        return _numbers(block, np.float64)
    values = ints / (_POW10[frac[0]] if len(frac) and (frac == frac[0]).all() else _POW10[frac])
    zero = np.flatnonzero(ints == 0)
    values[zero[buf[begins[zero]] == 45]] = -0.0
    return values


def _vertex_rows(block: bytes, n_lines: int, least: int, width: int) -> np.ndarray:
    """``(n_lines, width)`` float64 from a block of ``v`` or ``vt`` lines with at least ``least`` numbers each
    (missing columns 0, extra ones ignored, as the line-by-line parser does)."""
    if n_lines == 0:
        return np.zeros((0, width))
    buf = np.frombuffer(block, dtype=np.uint8)
    counts, begins, ends = _tokens_per_line(block, buf, n_lines, _FLOAT_CHARS)
    values = _decimals(block, buf, begins, ends)
    if len(values) != counts.sum() or counts.min() < least:
        raise NotFast
    if (counts == width).all():
        return values.reshape(-1, width)
    offset = np.cumsum(counts) - counts
    cols = np.arange(width)
    take = np.minimum(offset[:, None] + cols, len(values) - 1)
    return np.where(cols < counts[:, None], values[take], 0.0)


def _faces(block: bytes, n_lines: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(vertex index, vt index, has a vt, corners per line)`` per corner of a block of ``f`` bodies, indices as
    written (1-based or negative; the vt index is meaningless where there is none)."""
    if n_lines == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z.astype(bool), z
    buf = np.frombuffer(block + b" ", dtype=np.uint8)
    counts, begins, ends = _tokens_per_line(block, buf, n_lines, _INDEX_CHARS)
    if counts.min() < 3:
        raise NotFast
    slash = np.flatnonzero(buf == 47)
    values = _numbers(block.replace(b"/", b" "), np.int64)
    n_tok = len(begins)
    for width, t_filled in _uniform_layout(slash, begins, ends):
        if len(values) != width * n_tok:
            raise NotFast
        v = values[::width]
        if t_filled:
            return v, values[1::width], np.ones(n_tok, dtype=bool), counts
        return v, v, np.zeros(n_tok, dtype=bool), counts
    if (buf[begins] == 47).any():
        raise NotFast
    # Mixed corner forms: each slash's token and its place in the token; a field is filled when its slash is
    # followed by a number.
    slash_token = np.searchsorted(begins, slash, side="right") - 1
    if len(slash) and np.bincount(slash_token, minlength=n_tok).max() > 2:
        raise NotFast
    first_slash = np.arange(len(slash)) == np.searchsorted(slash_token, slash_token)
    filled = (buf[slash + 1] > 32) & (buf[slash + 1] != 47)
    has_t = np.zeros(n_tok, dtype=bool)
    has_t[slash_token[first_slash & filled]] = True
    fields = 1 + np.bincount(slash_token[filled], minlength=n_tok)
    if len(values) != fields.sum():
        raise NotFast
    offset = np.cumsum(fields) - fields
    vt = values[np.minimum(offset + 1, len(values) - 1)]
    return values[offset], vt, has_t, counts


def _uniform_layout(slash: np.ndarray, begins: np.ndarray, ends: np.ndarray):
    """``[(numbers per corner, has a vt)]`` when every corner has the same form with every field filled (``v``,
    ``v/vt``, ``v/vt/vn`` or ``v//vn``), checked from the slash positions alone; ``[]`` for mixed forms."""
    n = len(begins)
    if len(slash) == 0:
        return [(1, False)]
    if len(slash) == n and (slash > begins).all() and (slash < ends - 1).all():
        return [(2, True)]
    if len(slash) == 2 * n:
        first, second = slash[0::2], slash[1::2]
        if (first > begins).all() and (second < ends - 1).all():
            if (second > first + 1).all():
                return [(3, True)]
            if (second == first + 1).all():
                return [(2, False)]
    return []


def _resolve(index: np.ndarray, count: np.ndarray) -> np.ndarray:
    """0-based indices from OBJ ones (``count``: entries so far per corner); :class:`NotFast` when any is 0 or out
    of range (the line-by-line parser words that error)."""
    out = np.where(index > 0, index - 1, index + count)
    if (index == 0).any() or ((out < 0) | (out >= count)).any():
        raise NotFast
    return out


def _face_groups(events: list[tuple[int, str]], f_lines: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Each face line's group id and the group names, numbered in order of first appearance (``default`` for
    faces before any group line)."""
    if len(f_lines) and (not events or f_lines[0] < events[0][0]):
        events = [(int(f_lines[0]) - 1, "default")] + events
    names: list[str] = []
    index: dict[str, int] = {}
    ids = []
    for _, name in events:
        if name not in index:
            index[name] = len(names)
            names.append(name)
        ids.append(index[name])
    if not len(f_lines):
        return np.zeros(0, dtype=np.int32), names
    at = np.searchsorted(np.array([e[0] for e in events]), f_lines, side="right") - 1
    return np.asarray(ids, dtype=np.int32)[at], names
