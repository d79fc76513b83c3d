"""MHMIX: the MakeHuman seam style at every resolution and on every MakeHuman body topology.

MH10000 (``core.data.datasets``) holds the hm08 base body decimated to 10,000 faces only, so a model trained on it
alone loses whole seams on the same style at 27,000 faces (the full-resolution proxies: 1-3 shells where the artist
has 9, ``bench/results/bundled_model.md``). MHMIX adds, on the same generated bodies and the same
train / validation / test assignment as MH10000 (so no body shape crosses splits):

- the MakeHuman proxies (``proxymeshes/*.obj``: other topologies of the same body, four with the hm08 layout and
  ``female1605`` with its own) fitted to the bodies through their ``.proxy`` files (``core.data.proxy``), at full
  resolution or decimated (seam-preserving, ``core.data.decimate``) to a drawn face count;
- the base body itself at full resolution (26,700 faces).

Body ``i`` of a split gives :func:`variants` ``(kind, faces)`` pairs; every mesh is written as
``<split>/<name>.obj`` with a record, and ``manifest.json`` lists the splits (:func:`core.data.datasets.load_split`
reads it). The real proxy files at their rest shape are never written here: they are what the bundled model is
measured on (``bench/bench_bundled_model.py``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from core.data.datasets import MH10000Config, _paths, default_data_dir, split_assignment
from core.errors import GraphSeamError
from core.io.atomic import atomic_write_json
from core.progress import ProgressCallback, report

MIX_SCHEMA_VERSION = 1
PROXIES = ("female_generic", "female_muscle_13442", "male_generic", "male_muscle_13290", "female1605")
BODY = "body"
LOW_POLY = ("female1605",)
"""Proxies small enough to use at their own resolution only."""


@dataclass(frozen=True)
class MixConfig:
    """What an MHMIX build holds. ``bodies``: the generated bodies (MH10000's assignment for ``bodies=99``);
    ``train_every``: a training body gives meshes when its index is a multiple of this; ``decimate_to``: the face
    counts a decimated variant draws from."""

    bodies: int = 99
    seed: int = 0
    train_every: int = 2
    decimate_to: tuple = (6000, 10000, 16000)
    schema_version: int = MIX_SCHEMA_VERSION


def variants(config: MixConfig, index: int, split: str) -> list[tuple[str, int | None]]:
    """``(kind, faces)`` of the meshes body ``index`` gives (``faces`` None: full resolution). Held-out bodies
    give every proxy and the body at full resolution; a training body one proxy (in turn), at full resolution or
    decimated (in turn), and every third one the full-resolution body too."""
    if split != "train":
        return [(p, None) for p in PROXIES] + [(BODY, None)]
    if index % config.train_every:
        return []
    k = index // config.train_every
    proxy = PROXIES[k % len(PROXIES)]
    rng = np.random.default_rng([int(config.seed), int(index), 11])
    faces = None if proxy in LOW_POLY or (k // len(PROXIES)) % 2 == 0 else int(rng.choice(config.decimate_to))
    out = [(proxy, faces)]
    if k % 3 == 0:
        out.append((BODY, None))
    return out


def build_mix(out_dir: str | Path, data_dir: str | Path | None = None, config: MixConfig = MixConfig(),
              progress: ProgressCallback | None = None) -> dict:
    """Build (or finish) MHMIX in ``out_dir``; returns the manifest (also written as ``manifest.json``)."""
    from core.data.family import BodyFamily

    out_dir = Path(out_dir)
    data_dir = Path(data_dir) if data_dir is not None else default_data_dir()
    base, targets = _paths(data_dir)
    old = out_dir / "manifest.json"
    if old.is_file() and json.loads(old.read_text()).get("config") not in (None, _config_dict(config)):
        raise GraphSeamError(f"{out_dir}: holds an MHMIX build with other settings; use another folder")
    splits = split_assignment(MH10000Config.for_count(config.bodies, seed=config.seed))
    family, whole = BodyFamily(base, targets), BodyFamily(base, targets, group=None)
    total = sum(len(variants(config, i, splits[i])) for i in range(config.bodies))
    records = []
    for i in range(config.bodies):
        body = None  # built at the first of its meshes that is not on disk yet, once for all of them
        for kind, faces in variants(config, i, splits[i]):
            name = f"{kind}_{i:03d}" + (f"_{faces // 1000}k" if faces else "")
            rec_path = out_dir / "records" / f"{name}.json"
            if rec_path.is_file() and (out_dir / splits[i] / f"{name}.obj").is_file():
                records.append(json.loads(rec_path.read_text()))
            else:
                body = body if body is not None else family.body(config.seed, i)
                records.append(_build_one(out_dir, data_dir, body, whole, config, i, splits[i], kind, faces, name))
            report(progress, "mhmix", len(records), total)
    manifest = {"schema_version": MIX_SCHEMA_VERSION, "dataset": "MHMIX", "config": _config_dict(config),
                "source": {"base": str(base), "targets": str(targets)},
                "split": {s: [r["file"] for r in records if r["split"] == s] for s in ("train", "val", "test")},
                "meshes": records}
    atomic_write_json(out_dir / "manifest.json", manifest)
    return manifest


def _config_dict(config: MixConfig) -> dict:
    d = asdict(config)
    d["decimate_to"] = list(d["decimate_to"])
    return d


def _build_one(out_dir: Path, data_dir: Path, body, whole, config: MixConfig, index: int, split: str, kind: str,
               faces: int | None, name: str) -> dict:
    """Write one mesh of body ``index`` (the generated ``body``; ``whole``: the family of the whole base that
    proxies are fitted on) and its record."""
    from core.data.decimate import decimate, seam_preservation_problems
    from core.data.proxy import fitted_meshes
    from core.io.obj import write_obj
    from core.mesh import shell_labels

    t0 = time.perf_counter()
    if kind == BODY:
        mesh = body
    else:
        proxy = data_dir / "makehuman" / "proxymeshes" / f"{kind}.obj"
        (mesh,) = fitted_meshes(proxy, [body], whole)
    seed = None
    if faces is not None and faces < mesh.n_faces:
        seed = int(config.seed) * 1_000_003 + index
        small = decimate(mesh, faces, seed=seed)
        problems = seam_preservation_problems(mesh, small)
        if problems:
            raise GraphSeamError(f"MHMIX {name}: decimation broke the seams: {'; '.join(problems)}")
        mesh = small
    path = out_dir / split / f"{name}.obj"
    write_obj(path, mesh, quads=seed is None)
    record = {"name": name, "index": int(index), "split": split, "kind": kind, "file": f"{split}/{name}.obj",
              "faces": int(mesh.n_faces), "decimated_to": faces if seed is not None else None,
              "decimate_seed": seed, "seam_edges": int(mesh.uv_seams.sum()),
              "shells": int(shell_labels(mesh, mesh.uv_seams)[0]), "family": body.metadata["family"],
              "seconds": time.perf_counter() - t0}
    atomic_write_json(out_dir / "records" / f"{name}.json", record)
    return record
