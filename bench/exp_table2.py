"""Table 2 of the paper on MH10000: post-processing variants on the best Table 1 model's test predictions.

Rows (all on the same probabilities, all flattened by ``core.uv.unwrap.unwrap(quality='final')`` unless said):
- thresholded seams (before post-processing);
- DST alone: threshold -> small-shell merge -> Distortion Steiner Tree, no skeleton (``skeleton_distance=0``);
- skeleton alone: threshold -> skeleton -> merge (``dst=False``);
- skeleton + DST: the paper's stages with the skeleton and merge nested in the threshold;
- skeleton + DST + seam ends: the project's default ``postprocess`` (``core.seams.ends`` after DST closes short gaps
  between open seam ends and prunes short stubs), and DST alone + seam ends;
- the paper's per-threshold thinning and merge (``nested=False``), without and with DST, side by side;
- skeleton + DST, then SLIM run longer (``slim_iterations=60``, tolerance 1e-5), the "more optimisation" refinement;
- skeleton + DST, then xatlas on the predicted shells (``xatlas.parametrize`` on the mesh cut along the seams:
  xatlas may cut each shell further into charts), standing in for Autocuts / OptCuts, which are not available here;
- xatlas on the whole mesh (no learned seams) and the artist's seams through the same unwrap, for reference.

Usage::

    nice -n 10 python -m bench.exp_table2 [--arch ARCH | --model NAME]   (default: the best Table 1 row by test F1)

The post-processing variants run through ``core.pipeline.seams_from_probabilities`` (the pipeline's own sequence
of steps, with other parameters); each variant's seams are then unwrapped alone (``core.seams.tuning.uv_figures``).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
import torch

from bench.common import RESULTS, machine_note, md_table, num, write_table
from bench.exp_common import MH10000_DIR, UV_OPTIONS, load_mh10000, model_folder, probabilities, uv_figures
from core.learn.checkpoint import load_model
from core.mesh import seams_from_corner_uvs, shell_labels
from core.pipeline import seams_from_probabilities
from core.seams.postprocess import PostprocessParams
from core.uv.cut import cut_mesh
from core.uv.distortion import distortion_report

HEADER = ["variant", "area distortion", "shells", "min shell", "shells < min", "flips", "seam edges", "seconds"]


def xatlas_figures(mesh, seams: np.ndarray | None, min_shell_faces: int) -> dict:
    """``xatlas.parametrize`` on ``mesh`` cut along ``seams`` (or on the whole mesh when None); shells are its
    charts (read back from the corner UVs), figures per shared/docs/metrics.md."""
    import xatlas

    t = time.perf_counter()
    if seams is None:
        v, f = mesh.vertices, mesh.faces
    else:
        cut = cut_mesh(mesh, seams & mesh.topology.interior)
        v, f = cut.vertices, cut.faces
    _, indices, uvs = xatlas.parametrize(np.ascontiguousarray(v, dtype=np.float32),
                                         np.ascontiguousarray(f, dtype=np.uint32))
    corner_uvs = uvs[indices].astype(np.float64)
    seconds = time.perf_counter() - t
    out_seams = seams_from_corner_uvs(mesh, corner_uvs)
    n, shell = shell_labels(mesh, out_seams)
    rep = distortion_report(mesh, corner_uvs, shell)
    sizes = np.bincount(shell)
    return {"area_distortion": float(rep["area_distortion"]), "shells": int(n), "min_shell": int(sizes.min()),
            "small_shells": int((sizes < max(min_shell_faces, 1)).sum()), "flips": int(rep["flips"]),
            "seam_edges": int(out_seams.sum()), "seconds": seconds}


def _ours(mesh, seams, min_shell, options=UV_OPTIONS) -> dict:
    f = uv_figures(mesh, seams, min_shell, options)
    f["seam_edges"] = int((seams & mesh.topology.interior).sum())
    return f


def run_table2(test_set, probs, params: PostprocessParams = PostprocessParams(), log=print) -> tuple[list, dict]:
    """Rows (``HEADER``) averaged over the test meshes, and the raw per-variant per-mesh figures."""
    ms = params.min_shell_faces
    long_slim = replace(UV_OPTIONS, slim_iterations=60, slim_tolerance=1e-5)
    variants: dict[str, list[dict]] = {}

    def add(name, fig):
        variants.setdefault(name, []).append(fig)

    no_ends = replace(params, max_gap=0, max_spur=0)  # the paper's stages only
    for (mesh, truth), p in zip(test_set, probs):
        t = time.perf_counter()
        default = seams_from_probabilities(mesh, p, params)
        t_default = time.perf_counter() - t
        t = time.perf_counter()
        dst_stages = seams_from_probabilities(mesh, p, replace(params, skeleton_distance=0))
        dst_only = dst_stages["dst"]
        t_dst = time.perf_counter() - t
        t = time.perf_counter()
        paper = seams_from_probabilities(mesh, p, replace(no_ends, nested=False))
        t_paper = time.perf_counter() - t
        add("thresholded (BPP)", _ours(mesh, default["threshold"], ms))
        add("DST alone (no skeleton)", dict(_ours(mesh, dst_only, ms), post_seconds=t_dst))
        add("skeleton alone (no DST)", _ours(mesh, default["merge"], ms))
        add("skeleton + DST", _ours(mesh, default["dst"], ms))
        add("skeleton + DST + seam ends (default)", dict(_ours(mesh, default["ends"], ms), post_seconds=t_default))
        add("DST alone + seam ends", dict(_ours(mesh, dst_stages["ends"], ms), post_seconds=t_dst))
        add("paper's thinning + merge (nested off), no DST", _ours(mesh, paper["merge"], ms))
        add("paper's thinning + merge (nested off) + DST", dict(_ours(mesh, paper["dst"], ms), post_seconds=t_paper))
        add("skeleton + DST, SLIM 60 iterations", _ours(mesh, default["dst"], ms, long_slim))
        add("skeleton + DST, then xatlas on the shells", xatlas_figures(mesh, default["dst"], ms))
        add("xatlas alone (whole mesh)", xatlas_figures(mesh, None, ms))
        add("artist seams (same unwrap)", _ours(mesh, truth, ms))
        add("artist seams, SLIM 60 iterations", _ours(mesh, truth, ms, long_slim))
        log(f"{mesh.name}: done")
    rows = []
    for name, figs in variants.items():
        rows.append([name, num(np.mean([f["area_distortion"] for f in figs])),
                     num(np.mean([f["shells"] for f in figs]), 1), min(f["min_shell"] for f in figs),
                     sum(f["small_shells"] for f in figs), sum(f["flips"] for f in figs),
                     num(np.mean([f["seam_edges"] for f in figs]), 0),
                     num(np.mean([f["seconds"] + f.get("post_seconds", 0.0) for f in figs]), 2)])
    return rows, {"variants": variants, "params": params.to_dict()}


def best_arch(results_dir=RESULTS) -> str:
    """The Table 1 row with the highest test F1 (from bench/results/exp_table1.json)."""
    data = json.loads((results_dir / "exp_table1.json").read_text())
    return max(data["rows"], key=lambda a: data["rows"][a]["detection"]["f1"])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(MH10000_DIR))
    ap.add_argument("--arch", help="Table 1 model to use (default: the best by test F1)")
    ap.add_argument("--model", help="a model folder name under bench/data/exp_models, else bench/models "
                                         "(overrides --arch)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)  # measured: 2 threads are 3-4x slower than 1 on these loaded cores
    t0 = time.perf_counter()
    name = args.model or f"table1_{args.arch or best_arch()}"
    model = load_model(model_folder(name))
    facts = model.metadata.get("exp_facts", {})
    test = load_mh10000(args.data)["test"]
    probs = probabilities(model, test)
    params = PostprocessParams()
    rows, data = run_table2(test, probs, params)
    wall = time.perf_counter() - t0
    text = "\n".join([
        "# Table 2 on MH10000: post-processing variants", "",
        f"Machine: {machine_note()}", "",
        f"Model: bench/data/exp_models/{name} (`{model.config.arch}`, {facts.get('train_meshes')} training bodies, "
        f"{facts.get('epochs')} epochs, {facts.get('train_seconds', 0):.0f} s of training); its predictions on the "
        f"{len(test)} MH10000 test bodies ({test[0][0].n_faces} faces each). "
        f"Post-processing parameters: {params.to_dict()}. Figures are means over the test bodies (min shell: the "
        "smallest over them; shells < min and flips: totals). Area distortion is per-shell scaled "
        "(shared/docs/metrics.md). 'seconds' = unwrap (or xatlas) time plus, where given, post-processing time, "
        "mean per body, on loaded shared cores.", "",
        "Autocuts and OptCuts are not available on this machine; the refinement rows use SLIM run longer on our "
        "seams, and xatlas run on the mesh cut along our seams (it adds its own cuts where it needs them).", "",
        md_table(HEADER, rows), "",
        f"Whole run: {wall:.0f} s.", ""])
    data.update({"model": name, "machine": machine_note(), "wall_seconds": wall})
    write_table("exp_table2", text, data)


if __name__ == "__main__":
    main()
