"""``graphseam predict MESH --model DIR --out PROBS.npz``: seam probabilities over the canonical edges."""

from __future__ import annotations

import numpy as np

from core.io import load_mesh
from core.io.atomic import atomic_path


def register(sub) -> None:
    p = sub.add_parser("predict", help="seam probabilities of a mesh from a trained model")
    p.add_argument("mesh", help="the mesh file (.obj, .ply, .gltf or .glb)")
    p.add_argument("--model", required=True, help="model folder written by `graphseam train`")
    p.add_argument("--out", required=True, help="output .npz (keys: probabilities (E,), edges (E,2))")
    p.add_argument("--group", help="OBJ group to take (e.g. body)")
    p.add_argument("--threshold", type=float, default=0.5, help="for the printed seam count only (default 0.5)")
    p.add_argument("--orders", type=int, default=1,
                   help="average the model over this many endpoint orders (2 = both orders of every edge; "
                        "default 1; costs that many predictions)")
    p.set_defaults(func=run)


def write_probabilities(path, edges: np.ndarray, probabilities: np.ndarray) -> None:
    """Atomically write ``probabilities (E,) float32`` and ``edges (E,2) int64`` to an ``.npz`` file."""
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, probabilities=probabilities.astype(np.float32), edges=edges.astype(np.int64))


def run(args) -> int:
    from core.learn.familiarity import predict_and_assess
    from core.learn.infer import load_inference_model as load_model

    model = load_model(args.model)
    mesh = load_mesh(args.mesh, group=args.group)
    probabilities, found = predict_and_assess(mesh, model, args.threshold, args.orders)
    write_probabilities(args.out, mesh.edges, probabilities)
    n = int((probabilities >= args.threshold).sum())
    print(f"{mesh.n_edges} edges, {n} with seam probability >= {args.threshold:g}; wrote {args.out}")
    if found is not None:
        print(f"{mesh.name}: {found.line()}")
    return 0
