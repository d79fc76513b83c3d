"""Where a glTF's ``uri`` may point: a regular file inside the asset's own folder, or a ``data:`` URI.

A ``uri`` is percent-decoded, joined to the folder of the ``.gltf`` / ``.glb`` file and resolved (``..`` and
symbolic links followed); anything that lands outside that folder, an absolute path, a URL with a scheme
(``file:``, ``http:``), or a target that is not a regular file (a FIFO, a device, a folder) is refused with
:class:`UriRefused`. The refusal for a target outside the folder is the same whether it exists or not and never
touches it, so a hostile asset learns nothing about the machine. Reads are bounded: by the declared
``byteLength`` and by :func:`core.limits.max_buffer_bytes`, checked before a byte is read.
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import stat
from pathlib import Path
from urllib.parse import unquote, unquote_to_bytes

from core.limits import brief, max_buffer_bytes

_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")
_CHUNK = 1 << 24


class UriRefused(ValueError):
    """A ``uri`` GraphSeam will not follow, or a file it will not read; the message says why (no file name)."""


def is_data_uri(uri) -> bool:
    return isinstance(uri, str) and uri[:5].lower() == "data:"


def decode_data_uri(uri: str) -> bytes:
    """The bytes of a ``data:[<type>][;base64],<payload>`` URI."""
    head, sep, payload = uri.partition(",")
    if not sep:
        raise UriRefused("malformed data: uri (no ',')")
    if len(payload) > 2 * max_buffer_bytes():
        raise UriRefused(f"data: uri larger than the limit of {max_buffer_bytes()} bytes")
    if head.lower().endswith(";base64"):
        try:
            return base64.b64decode(payload, validate=False)
        except (binascii.Error, ValueError):
            raise UriRefused("malformed base64 in a data: uri") from None
    return unquote_to_bytes(payload)


def resolve_asset_uri(asset: str | Path, uri) -> Path:
    """The file a relative ``uri`` of the asset ``asset`` names, when it lies inside the asset's folder (after
    percent-decoding, ``..`` and symbolic links); :class:`UriRefused` otherwise. The target is not opened."""
    outside = UriRefused("not a file inside the asset's folder (GraphSeam reads only files beside the glTF, "
                         "and data: URIs)")
    if not isinstance(uri, str) or not uri.strip():
        raise UriRefused("the uri is not a non-empty string")
    if _SCHEME.match(uri) or uri.startswith(("/", "\\")):
        raise outside
    rel = unquote(uri)
    if "\x00" in rel or _SCHEME.match(rel) or os.path.isabs(rel) or rel.startswith("\\"):
        raise outside
    base = Path(os.path.abspath(asset)).parent.resolve()
    try:
        target = (base / rel).resolve()
    except (OSError, RuntimeError):  # a symlink loop
        raise outside from None
    if target != base and base not in target.parents:
        raise outside
    return target


def read_asset_file(target: Path, length: int | None, limit: int | None = None) -> bytes:
    """The first ``length`` bytes (all when None) of the regular file ``target``, refusing before any read a
    file that is not regular, is shorter than ``length`` or is larger than ``limit`` (default
    :func:`core.limits.max_buffer_bytes`). ``OSError`` when it cannot be opened."""
    limit = max_buffer_bytes() if limit is None else limit
    if length is not None and length > limit:
        raise UriRefused(f"its byteLength {brief(length)} is more than the limit of {limit} bytes "
                         "(GRAPHSEAM_MAX_BUFFER_BYTES)")
    if not stat.S_ISREG(os.stat(target).st_mode):
        raise UriRefused("not a regular file")
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(target, flags)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UriRefused("not a regular file")
        want = st.st_size if length is None else length
        if want > limit:
            raise UriRefused(f"the file is larger than the limit of {limit} bytes (GRAPHSEAM_MAX_BUFFER_BYTES)")
        if st.st_size < want:
            raise UriRefused(f"the file is shorter than the buffer's byteLength {want}")
        parts, got = [], 0
        while got < want:
            part = os.read(fd, min(_CHUNK, want - got))
            if not part:
                break
            parts.append(part)
            got += len(part)
    finally:
        os.close(fd)
    if got < want:
        raise UriRefused(f"the file is shorter than the buffer's byteLength {want}")
    return b"".join(parts)
