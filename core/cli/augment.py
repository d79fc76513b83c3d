"""``graphseam augment``: noisy copies of a labelled mesh (labels unchanged), written as OBJ with UVs."""

from __future__ import annotations

from pathlib import Path

from core.progress import report
from core.cli.progressbar import ProgressBar


def register(sub) -> None:
    p = sub.add_parser("augment", help="noisy copies of a labelled mesh (UV seams unchanged)")
    p.add_argument("mesh", help="the mesh file (.obj, .ply, .gltf or .glb)")
    p.add_argument("--group", help="OBJ group to take (e.g. body)")
    p.add_argument("--copies", type=int, required=True, help="number of copies")
    p.add_argument("--fraction", type=float, required=True, help="share of vertices moved in each copy, 0..1")
    p.add_argument("--mean", type=float, default=0.0, help="noise mean, in mean edge lengths (default 0)")
    p.add_argument("--std", type=float, required=True, help="noise standard deviation, in mean edge lengths")
    p.add_argument("--seed", type=int, default=0, help="random seed (copy i depends only on seed and i; default 0)")
    p.add_argument("--out", required=True, help="output folder (<name>_aug_000.obj ...)")
    p.set_defaults(func=run)


def run(args) -> int:
    from core.data.augment import augment, check_augment_args
    from core.io import load_mesh
    from core.io.obj import write_obj

    check_augment_args(args.copies, args.fraction, args.mean, args.std)
    mesh = load_mesh(args.mesh, group=args.group)
    copies = augment(mesh, args.copies, args.fraction, args.mean, args.std, seed=args.seed)
    stem = Path(args.mesh).stem
    group = args.group or mesh.group_names[0]
    with ProgressBar(enabled=None if not args.quiet else False) as bar:
        for i, copy in enumerate(copies):
            header = (f"GraphSeam augment of {Path(args.mesh).name}: copy {i}, seed {args.seed}, fraction "
                      f"{args.fraction}, noise N({args.mean}, {args.std}^2) x mean edge length "
                      f"{mesh.mean_edge_length:.6g}")
            write_obj(Path(args.out) / f"{stem}_aug_{i:03d}.obj", copy, group=group, header=header, quads=True)
            report(bar, "augment", i + 1, len(copies))
    if not args.quiet:
        print(f"wrote {len(copies)} augmented copies to {args.out}")
    return 0
