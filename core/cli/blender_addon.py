"""``graphseam blender-addon --out graphseam.zip``: the Blender add-on as a zip for Edit > Preferences > Add-ons >
Install (or ``bpy.ops.preferences.addon_install``).

The zip holds the ``graphseam_blender`` package as it is installed with GraphSeam (pure bpy and standard library;
it runs ``graphseam blender ...`` in a subprocess). ``--executable`` bakes in the command the add-on runs by default
(its preference can still change it); without it the default is ``graphseam`` on PATH.
"""

from __future__ import annotations

import importlib.util
import json
import shlex
import zipfile
from pathlib import Path

from core.errors import GraphSeamError
from core.io.atomic import atomic_path

PACKAGE = "graphseam_blender"
DEFAULTS_FILE = "defaults.json"


def register(sub) -> None:
    p = sub.add_parser("blender-addon", help="build the Blender add-on zip (install it in Blender's preferences)")
    p.add_argument("--out", required=True, help="the .zip to write")
    p.add_argument("--executable", help="the graphseam command line the add-on runs by default (default: "
                                        "`graphseam` on PATH), e.g. /opt/graphseam/bin/graphseam")
    p.set_defaults(func=run)


def addon_folder() -> Path:
    """The folder of the installed ``graphseam_blender`` package (found without importing it)."""
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise GraphSeamError(f"the {PACKAGE} package is not installed with this graphseam (reinstall it: "
                             "pip install -e . in the checkout)")
    return Path(list(spec.submodule_search_locations)[0])


def build_addon_zip(out: str | Path, executable: str | None = None) -> list[str]:
    """Write the add-on zip to ``out``; returns the names it holds."""
    out = Path(out)
    if out.suffix.lower() != ".zip":
        raise GraphSeamError(f"{out}: the add-on must be written as a .zip file")
    if executable is not None and not shlex.split(executable):
        raise GraphSeamError("--executable is empty")
    folder = addon_folder()
    files = sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)
    names = []
    with atomic_path(out, suffix=".zip") as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            for f in files:
                name = f"{PACKAGE}/{f.relative_to(folder).as_posix()}"
                z.write(f, name)
                names.append(name)
            if executable is not None:
                name = f"{PACKAGE}/{DEFAULTS_FILE}"
                z.writestr(name, json.dumps({"executable": executable}, indent=2) + "\n")
                names.append(name)
    return names


def run(args) -> int:
    names = build_addon_zip(args.out, args.executable)
    print(f"wrote {args.out} ({len(names)} files): in Blender, Edit > Preferences > Add-ons > Install..., then "
          f"enable \"GraphSeam\"")
    return 0
