"""Built datasets. MH10000: the counterpart of the paper's CG10000, from the MakeHuman family.

``build_mh10000(out_dir, data_dir)`` makes ``count`` (99) bodies with :mod:`core.data.family`, decimates each to
``faces`` (10000) triangles with :func:`core.data.decimate.decimate` (seams and shells kept; a different collapse seed
per body, so every body has its own tessellation) and writes::

    out_dir/train/mh_000.obj ...      93 bodies (with the 99 default)
    out_dir/val/mh_0xx.obj ...         3
    out_dir/test/mh_0xx.obj ...        3
    out_dir/records/mh_000.json ...   one record per finished body (written last, so it marks the body done)
    out_dir/manifest.json             schema version, settings, split, per-body records, timing summary

Body ``i`` depends only on ``(seed, i)``, and every file is written atomically, so the build is resumable (finished
bodies are skipped) and parallel-safe (several workers or several processes may run on one folder; at worst a body
is built twice, identically). The split is a seeded permutation of the indices.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from core.errors import GraphSeamError
from core.io.atomic import atomic_write_json, atomic_write_text
from core.progress import CancelToken, ProgressCallback, report

MANIFEST_SCHEMA_VERSION = 1
SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class MH10000Config:
    """Settings of an MH10000 build (stored in its manifest)."""

    count: int = 99
    faces: int = 10000
    seed: int = 0
    val: int = 3
    test: int = 3
    group: str = "body"
    schema_version: int = MANIFEST_SCHEMA_VERSION

    @classmethod
    def for_count(cls, count: int = 99, faces: int = 10000, seed: int = 0) -> "MH10000Config":
        """The paper's 93/3/3 proportions for ``count`` bodies (at least one validation and one test body)."""
        held_out = max(1, int(round(count * 3 / 99)))
        return cls(count=int(count), faces=int(faces), seed=int(seed), val=held_out, test=held_out)


def default_data_dir() -> Path:
    """``../shared/data`` beside the working directory, else beside the project checkout."""
    for root in (Path.cwd(), Path(__file__).resolve().parents[2]):
        candidate = root.parent / "shared" / "data"
        if candidate.is_dir():
            return candidate
    return Path.cwd().parent / "shared" / "data"


def split_assignment(config: MH10000Config) -> dict[int, str]:
    """Body index -> ``train``/``val``/``test``: a seeded permutation, ``val`` and ``test`` bodies taken first."""
    if config.val + config.test >= config.count:
        raise GraphSeamError(f"count {config.count} leaves no training bodies after {config.val} validation and "
                             f"{config.test} test bodies")
    order = np.random.default_rng([int(config.seed), 7]).permutation(config.count)
    out = {}
    for rank, i in enumerate(order.tolist()):
        out[i] = "val" if rank < config.val else "test" if rank < config.val + config.test else "train"
    return out


def _paths(data_dir: Path) -> tuple[Path, Path]:
    base = data_dir / "makehuman" / "base" / "base.obj"
    targets = data_dir / "makehuman" / "targets"
    if not base.is_file():
        raise GraphSeamError(f"{base}: MakeHuman base mesh not found (is --data the shared data folder?)")
    return base, targets


_WORKER: dict = {}


def _worker_init(base: str, targets: str, group: str) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from core.data.family import BodyFamily

    _WORKER["family"] = BodyFamily(base, targets, group=group)


def build_body(out_dir: Path, config: MH10000Config, index: int, split: str) -> dict:
    """Build, decimate and write body ``index``; returns (and writes) its record."""
    from core.data.decimate import decimate, seam_preservation_problems
    from core.io.obj import write_obj
    from core.mesh import shell_labels

    family = _WORKER["family"]
    t0 = time.perf_counter()
    body = family.body(config.seed, index)
    t1 = time.perf_counter()
    small = decimate(body, config.faces, seed=int(config.seed) * 1_000_003 + index)
    t2 = time.perf_counter()
    problems = seam_preservation_problems(body, small)
    if problems:
        raise GraphSeamError(f"MH10000 body {index}: decimation broke the seams: {'; '.join(problems)}")
    name = f"mh_{index:03d}"
    path = out_dir / split / f"{name}.obj"
    write_obj(path, small, group=config.group)
    t3 = time.perf_counter()
    record = {
        "name": name, "index": int(index), "split": split, "file": f"{split}/{name}.obj",
        "vertices": small.n_vertices, "faces": small.n_faces, "seam_edges": int(small.uv_seams.sum()),
        "shells": shell_labels(small, small.uv_seams)[0], "source_faces": body.n_faces,
        "source_seam_edges": int(body.uv_seams.sum()), "decimate_seed": int(config.seed) * 1_000_003 + index,
        "family": {k: v for k, v in body.metadata["family"].items()},
        "seconds": {"family": t1 - t0, "decimate": t2 - t1, "check_and_write": t3 - t2, "total": t3 - t0},
    }
    atomic_write_json(out_dir / "records" / f"{name}.json", record)
    return record


def _build_one(args) -> dict:
    out_dir, config, index, split = args
    return build_body(Path(out_dir), config, index, split)


def _done(out_dir: Path, index: int, split: str) -> dict | None:
    name = f"mh_{index:03d}"
    rec_path = out_dir / "records" / f"{name}.json"
    if not rec_path.is_file() or not (out_dir / split / f"{name}.obj").is_file():
        return None
    try:
        record = json.loads(rec_path.read_text())
    except (OSError, ValueError):
        return None
    return record if record.get("split") == split else None


def build_mh10000(out_dir: str | Path, data_dir: str | Path | None = None, config: MH10000Config = MH10000Config(),
                  workers: int = 1, progress: ProgressCallback | None = None,
                  cancel: CancelToken | None = None) -> dict:
    """Build (or finish building) MH10000 in ``out_dir``; returns the manifest (also written as manifest.json)."""
    out_dir = Path(out_dir)
    data_dir = Path(data_dir) if data_dir is not None else default_data_dir()
    base, targets = _paths(data_dir)
    old = out_dir / "manifest.json"
    if old.is_file():
        try:
            previous = json.loads(old.read_text()).get("config", {})
        except ValueError:
            previous = {}
        if previous and previous != asdict(config):
            raise GraphSeamError(f"{out_dir}: holds an MH10000 build with other settings ({previous}); "
                                 "use another --out folder")
    splits = split_assignment(config)
    # Validates the targets folder up front (clear error before any worker starts).
    _worker_init(str(base), str(targets), config.group)
    records = {i: r for i in range(config.count) if (r := _done(out_dir, i, splits[i])) is not None}
    todo = [i for i in range(config.count) if i not in records]
    t_start = time.perf_counter()
    report(progress, "mh10000", len(records), config.count)
    if workers > 1 and len(todo) > 1:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if hasattr(os, "fork") else mp.get_context()
        with ctx.Pool(min(workers, len(todo)), initializer=_worker_init,
                      initargs=(str(base), str(targets), config.group)) as pool:
            for record in pool.imap_unordered(_build_one, [(str(out_dir), config, i, splits[i]) for i in todo]):
                records[record["index"]] = record
                report(progress, "mh10000", len(records), config.count)
                if cancel is not None and cancel.cancelled:
                    pool.terminate()
                    cancel.raise_if_cancelled()
    else:
        for i in todo:
            if cancel is not None:
                cancel.raise_if_cancelled()
            records[i] = build_body(out_dir, config, i, splits[i])
            report(progress, "mh10000", len(records), config.count)
    wall = time.perf_counter() - t_start
    ordered = [records[i] for i in range(config.count)]
    totals = [r["seconds"]["total"] for r in ordered]
    manifest = {
        "schema_version": MANIFEST_SCHEMA_VERSION,
        "dataset": "MH10000",
        "config": asdict(config),
        "source": {"base": str(base), "targets": str(targets)},
        "split": {s: [r["file"] for r in ordered if r["split"] == s] for s in SPLITS},
        "bodies": ordered,
        "timing": {"bodies_built_this_run": len(todo), "workers": int(workers), "wall_seconds_this_run": wall,
                   "median_seconds_per_body": float(np.median(totals)),
                   "median_decimate_seconds": float(np.median([r["seconds"]["decimate"] for r in ordered]))},
    }
    atomic_write_json(out_dir / "manifest.json", manifest)
    atomic_write_text(out_dir / "README.txt",
                      "MH10000 built by `graphseam dataset mh10000` (GraphSeam). MakeHuman bodies (CC0) from the "
                      f"hm08 base and targets, decimated to {config.faces} faces with the artist UV seams kept.\n"
                      "See manifest.json for the split and the parameters of every body.\n")
    return manifest


def build_split(out_dir: str | Path, split: str, data_dir: str | Path | None = None,
                config: MH10000Config = MH10000Config()) -> list[dict]:
    """Build only the bodies of one split (e.g. the 3 test bodies, to check a model against them without the
    whole dataset): the same files and records :func:`build_mh10000` writes for them, no manifest."""
    base, targets = _paths(Path(data_dir) if data_dir is not None else default_data_dir())
    _worker_init(str(base), str(targets), config.group)
    return [build_body(Path(out_dir), config, i, s) for i, s in sorted(split_assignment(config).items()) if s == split]


def load_split(dataset_dir: str | Path, split: str) -> list:
    """Meshes of one split (``train``, ``val`` or ``test``) of a built dataset, in manifest order."""
    from core.io import load_mesh

    dataset_dir = Path(dataset_dir)
    path = dataset_dir / "manifest.json"
    if not path.is_file():
        raise GraphSeamError(f"{path}: no manifest (build the dataset first)")
    manifest = json.loads(path.read_text())
    if split not in manifest["split"]:
        raise GraphSeamError(f"{path}: no split {split!r}; splits are {', '.join(manifest['split'])}")
    return [load_mesh(dataset_dir / f) for f in manifest["split"][split]]
