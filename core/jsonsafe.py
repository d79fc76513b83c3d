"""Reading JSON from files GraphSeam does not control: bounded size and nesting, one exception for every failure.

:func:`parse` raises :class:`JsonProblem` (a ``ValueError``) whose message says what is wrong in words a user
can act on (``"invalid JSON at line 3 column 7: Expecting ','"``, ``"nested deeper than 100 levels"``); the
caller puts the file's name in front. Python's own parser turns a deep document into a ``RecursionError`` and a
5000-digit number into a ``ValueError``; neither escapes from here, and a document that parses but nests deeper
than :data:`~core.limits.MAX_JSON_DEPTH` is refused too, so no code that walks it recursively can overflow.
:func:`read_json` also bounds the file's size and refuses anything but a regular file (a FIFO would block).
"""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path

import numpy as np

from core.limits import MAX_JSON_BYTES, MAX_JSON_DEPTH

_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.S)


class JsonProblem(ValueError):
    """JSON text that cannot be used; the message has no file name (the caller adds it)."""


def nesting_depth(text: str) -> int:
    """Deepest nesting of arrays and objects in valid JSON ``text`` (0 for a scalar)."""
    if text.count("[") + text.count("{") == 0:
        return 0
    code = np.frombuffer(_STRING.sub("", text).encode("utf-8", "surrogatepass"), np.uint8)
    step = ((code == 0x5B) | (code == 0x7B)).astype(np.int32) - ((code == 0x5D) | (code == 0x7D))
    return int(np.cumsum(step).max(initial=0))


def parse(text: str | bytes, max_depth: int = MAX_JSON_DEPTH):
    """The JSON value of ``text``; :class:`JsonProblem` for invalid, too deeply nested or overlong-number text."""
    if isinstance(text, (bytes, bytearray, memoryview)):
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError:
            raise JsonProblem("not UTF-8 JSON text") from None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise JsonProblem(f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise JsonProblem(f"nested deeper than {max_depth} levels") from None
    except ValueError as exc:  # e.g. an integer with more digits than Python converts
        raise JsonProblem(f"invalid JSON ({str(exc).split(';')[0][:120]})") from None
    if text.count("[") + text.count("{") > max_depth and nesting_depth(text) > max_depth:
        raise JsonProblem(f"nested deeper than {max_depth} levels")
    return value


def read_json(path: str | Path, max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH):
    """The JSON value of the file ``path``. ``OSError`` when it cannot be read (``FileNotFoundError`` included),
    :class:`JsonProblem` when it is not a regular file, larger than ``max_bytes`` or not usable JSON."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise JsonProblem("not a regular file")
        if st.st_size > max_bytes:
            raise JsonProblem(f"larger than {max_bytes} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(max_bytes + 1)
    finally:
        os.close(fd)
    if len(raw) > max_bytes:
        raise JsonProblem(f"larger than {max_bytes} bytes")
    return parse(raw, max_depth)
