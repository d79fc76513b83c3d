"""``graphseam info MESH``: counts of a mesh and its UV seams."""

from __future__ import annotations

import json

from core.io import load_mesh
from core.mesh import Mesh, mesh_components, shell_labels


def mesh_info(mesh: Mesh) -> dict:
    """The figures ``graphseam info`` prints (polygon edges: triangulation diagonals not counted)."""
    topo = mesh.topology
    seams = mesh.uv_seams
    return {
        "vertices": mesh.n_vertices,
        "faces": int(mesh.metadata.get("n_polygons", mesh.n_faces)),
        "edges": mesh.n_polygon_edges,
        "seam_edges": int(seams.sum()),
        "shells": shell_labels(mesh, seams)[0] if mesh.has_uvs else 0,
        "boundary_edges": int(topo.boundary.sum()),
        "nonmanifold_edges": int(topo.nonmanifold.sum()),
        "components": mesh_components(mesh)[0],
    }


def register(sub) -> None:
    p = sub.add_parser("info", help="vertices, faces, edges, seams, shells of a mesh")
    p.add_argument("mesh", help="the mesh file (.obj, .ply, .gltf or .glb)")
    p.add_argument("--group", help="OBJ group to take (e.g. body)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    mesh = load_mesh(args.mesh, group=args.group)
    info = mesh_info(mesh)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        width = max(map(len, info))
        for k, v in info.items():
            print(f"{k:<{width}}  {v}")
    return 0
