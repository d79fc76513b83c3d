"""Build the app's first-launch character, ``resources/first_launch/female_generic_10k.obj``.

MakeHuman's ``female_generic`` proxy (CC0, ../shared/data/makehuman/proxymeshes, 13,866 quads) decimated to 10,000
triangles with its artist seams kept (``core.data.decimate``, seed 0), written with its own UV map, so the app opens
on a real artist-made character whose labels are the artist's seams, small enough to predict and flatten at once.
The provenance is written beside it (``PROVENANCE.md``).

Usage (from the repository root)::

    python scripts/make_first_launch.py [--data ../shared/data] [--out resources/first_launch]
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if not __package__:
    sys.path.insert(0, str(ROOT))

from core.data.decimate import decimate  # noqa: E402
from core.io import load_mesh  # noqa: E402
from core.io.atomic import atomic_write_text  # noqa: E402
from core.io.obj import write_obj  # noqa: E402
from core.mesh import shell_labels  # noqa: E402

SOURCE = ("makehuman", "proxymeshes", "female_generic.obj")
NAME = "female_generic_10k.obj"
FACES = 10_000
SEED = 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(ROOT.parent / "shared" / "data"), help="the shared data folder")
    parser.add_argument("--out", default=str(ROOT / "resources" / "first_launch"), help="output folder")
    args = parser.parse_args(argv)
    source = Path(args.data).joinpath(*SOURCE)
    mesh = load_mesh(source)
    small = decimate(mesh, FACES, seed=SEED)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    header = (f"GraphSeam first-launch character: MakeHuman {SOURCE[-1]} (CC0 1.0) decimated to {FACES} faces, "
              f"seed {SEED}, artist seams kept\nmade by scripts/make_first_launch.py; see PROVENANCE.md")
    write_obj(out / NAME, small, header=header, group="body")
    digest = hashlib.sha256(source.read_bytes()).hexdigest()
    shells = shell_labels(small, small.uv_seams)[0]
    atomic_write_text(out / "PROVENANCE.md", f"""# First-launch character: provenance

`{NAME}` is derived data, made by `python scripts/make_first_launch.py` from

- `../shared/data/{'/'.join(SOURCE)}` (sha256 `{digest}`): MakeHuman's `female_generic` proxy mesh, from
  github.com/makehumancommunity/makehuman-assets at commit 8cf9645b975a98eea056b140df11a1d278da0d10,
  `base/proxymeshes/female_generic/` (see ../shared/data/makehuman/PROVENANCE.md);
- license: CC0 1.0 Universal (as the source states: "This asset was explicitly released as CC0"); the derived
  file is CC0 as well.

What was done: loaded (its {mesh.metadata.get('n_polygons', mesh.n_faces)} polygons triangulated along their shorter
diagonals), decimated to {small.n_faces} triangles by seam-preserving half-edge collapses (`core.data.decimate`, seed
{SEED}; vertices keep their positions), written with its own UV map: {int(small.uv_seams.sum())} seam edges, {shells}
shells, {small.n_vertices} vertices. The app opens it when no mesh is named (`graphseam_gui.app.build_window`); its
labels are the artist's seams.
""")
    print(f"wrote {out / NAME}: {small.n_faces} faces, {int(small.uv_seams.sum())} seams, {shells} shells")
    return 0


if __name__ == "__main__":
    sys.exit(main())
