"""The add-on's side of the ``graphseam-blender`` protocol (docs/blender.md): pure standard library.

The add-on writes the active mesh as an exchange document (JSON, Blender's own vertex and polygon order), runs
``graphseam blender ACTION --mesh IN.json --json OUT.json ...`` and reads the result document back. Both carry
``protocol`` and ``version``; either side refuses the other's version when they differ, with a line saying which
one to update. ``core/cli/blender_exchange.py`` is GraphSeam's side (a test checks both versions agree).
"""

from __future__ import annotations

import json
import os
import tempfile

PROTOCOL = "graphseam-blender"
VERSION = 1


class GraphSeamCallError(Exception):
    """A graphseam run that failed: its message is one line, shown in Blender's report."""


def mesh_document(name: str, vertices, polygon_sizes, polygon_vertices, seams=()) -> dict:
    """The exchange document of a mesh.

    Args:
        name: the object's name (names the style-set entry and appears in messages).
        vertices: ``3 * V`` floats, the object-space positions in Blender's vertex order.
        polygon_sizes: ``P`` ints, the corner count of each polygon in Blender's polygon order.
        polygon_vertices: ``sum(polygon_sizes)`` ints, each polygon's vertices in its loop order.
        seams: ``2 * S`` ints, the vertex pairs of the edges marked as seams.
    """
    return {"protocol": PROTOCOL, "version": VERSION, "kind": "mesh", "name": str(name),
            "vertices": [float(x) for x in vertices], "polygon_sizes": [int(n) for n in polygon_sizes],
            "polygon_vertices": [int(v) for v in polygon_vertices], "seams": [int(v) for v in seams]}


def write_json(path: str, doc: dict) -> None:
    """Write ``doc`` compactly (float repr round-trips, so GraphSeam reads Blender's exact positions)."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".exchange.", suffix=".json", dir=folder)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, separators=(",", ":"))
    os.replace(tmp, path)


def check_header(doc, kind: str, where: str) -> dict:
    """``doc`` when it is this protocol's ``kind`` document at this version, else :class:`GraphSeamCallError`."""
    if not isinstance(doc, dict) or doc.get("protocol") != PROTOCOL:
        raise GraphSeamCallError(f"{where}: not a {PROTOCOL} document (is the graphseam executable right?)")
    version = doc.get("version")
    if version != VERSION:
        update = "the add-on" if isinstance(version, int) and version > VERSION else "graphseam"
        raise GraphSeamCallError(f"graphseam speaks {PROTOCOL} version {version!r}, this add-on {VERSION}: update "
                                 f"{update} (or rebuild the add-on with `graphseam blender-addon`)")
    if doc.get("kind") != kind:
        raise GraphSeamCallError(f"{where}: expected a {kind!r} document, got {doc.get('kind')!r}")
    return doc


def read_result(path: str, command: str) -> dict:
    """The result document a ``graphseam blender COMMAND`` run wrote to ``path``."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise GraphSeamCallError(f"graphseam blender {command} wrote no result") from None
    except (OSError, ValueError) as exc:
        raise GraphSeamCallError(f"graphseam blender {command}: unreadable result ({exc})") from None
    check_header(doc, "result", f"graphseam blender {command}")
    if doc.get("command") != command:
        raise GraphSeamCallError(f"graphseam blender {command} answered for {doc.get('command')!r}")
    return doc


def options_argv(**options) -> list:
    """Command-line flags from keyword options: ``min_shell_faces=25`` -> ``--min-shell-faces 25``; None and False
    are left out, True is a bare flag."""
    argv = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        argv += [flag] if value is True else [flag, str(value)]
    return argv


def progress_event(line: str):
    """The progress event of one stdout line of ``graphseam blender retrain`` (None for any other line)."""
    line = line.strip()
    if not line.startswith("{"):
        return None
    try:
        doc = json.loads(line)
    except ValueError:
        return None
    if not isinstance(doc, dict) or doc.get("protocol") != PROTOCOL or doc.get("kind") != "progress":
        return None
    return doc
