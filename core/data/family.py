"""MakeHuman body families: new bodies from the hm08 base mesh plus weighted morph targets.

Every generated body keeps the base body's topology and face-corner UVs, so it carries the artist's seams unchanged
(the labels are identical across the family; only the shape moves). A body is

    positions = base + sum_t weight_t * offsets_t

over the MakeHuman ``.target`` files (one ``index dx dy dz`` row per moved vertex, indices into all base.obj
vertices). Weights come from two sources:

- macro sliders (gender, age, muscle, weight, height, proportions, race mix), turned into per-target weights with the
  factor products MakeHuman uses (``../shared/data/makehuman/PROVENANCE.md``, "Targets");
- a handful of local modifiers from ``modifiers/modeling_modifiers.json`` (``<target>-<min>`` / ``<target>-<max>``
  pairs, a signed weight picks one side), drawn at moderate strength.

Targets are parsed once per process into sparse ``(rows, offsets)`` arrays and only when a sampled body uses them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.errors import GraphSeamError, MeshError
from core.io import load_mesh
from core.io.atomic import atomic_write_json
from core.io.obj import write_obj
from core.mesh import Mesh
from core.progress import CancelToken, ProgressCallback, report

FAMILY_SCHEMA_VERSION = 1
RACES = ("african", "asian", "caucasian")
GENDERS = ("female", "male")
AGES = ("baby", "child", "young", "old")
LEVELS = ("min", "average", "max")


class FamilyError(GraphSeamError):
    """A targets folder or base mesh that cannot make a body family."""


@dataclass(frozen=True)
class FamilySampling:
    """How far from the average body the sampler goes (slider values are MakeHuman's 0..1).

    Attributes:
        age: range of the age slider (0.5 = 25 years; 0.1875 and below = baby; 1 = 90 years).
        height: range of the height slider (0 and 1 give very short and very tall bodies).
        muscle, weight, proportions, gender: ranges of those sliders.
        local_count: local modifiers applied per body, picked at random.
        local_strength: their signed weights are uniform in ``[-local_strength, local_strength]``.
        height_range: accepted body heights (Y extent, MakeHuman units = decimetres); bodies outside are redrawn
            (checked for the ``body`` group only).
        local_groups: modifier groups the local modifiers come from (skipped: expressions, asymmetry, genitals).
    """

    gender: tuple[float, float] = (0.0, 1.0)
    age: tuple[float, float] = (0.3, 0.85)
    muscle: tuple[float, float] = (0.15, 0.85)
    weight: tuple[float, float] = (0.15, 0.85)
    height: tuple[float, float] = (0.25, 0.75)
    proportions: tuple[float, float] = (0.2, 0.8)
    local_count: int = 8
    local_strength: float = 0.5
    height_range: tuple[float, float] = (12.0, 22.0)
    local_groups: tuple[str, ...] = ("head", "forehead", "eyebrows", "neck", "eyes", "nose", "mouth", "ears", "chin",
                                     "cheek", "torso", "hip", "stomach", "buttocks", "pelvis", "armslegs", "breast")


# ---------------------------------------------------------------------------------------------------------------
# Target files


def parse_target(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Parse one ``.target`` file: ``(rows (K,) int64 base-vertex indices, offsets (K, 3) float64)``."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FamilyError(f"{path}: cannot read target ({exc.strerror or exc})") from None
    lines = [line for line in raw.split(b"\n") if line.strip() and not line.lstrip().startswith(b"#")]
    if not lines:
        return np.zeros(0, np.int64), np.zeros((0, 3), np.float64)
    try:
        table = np.array(b" ".join(lines).split(), dtype=np.float64).reshape(-1, 4)
    except ValueError:
        raise FamilyError(f"{path}: not a MakeHuman target (expected 'index dx dy dz' per line)") from None
    rows = table[:, 0].astype(np.int64)
    if (rows < 0).any() or not np.isfinite(table).all():
        raise FamilyError(f"{path}: negative vertex index or non-finite offset")
    return rows, table[:, 1:]


@lru_cache(maxsize=4096)
def _cached_target(path: str, mtime_ns: int) -> tuple[np.ndarray, np.ndarray]:
    rows, offsets = parse_target(path)
    rows.setflags(write=False)
    offsets.setflags(write=False)
    return rows, offsets


def load_target(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """:func:`parse_target` with a per-process cache (re-parsed when the file changes)."""
    path = Path(path)
    return _cached_target(str(path.resolve()), path.stat().st_mtime_ns)


# ---------------------------------------------------------------------------------------------------------------
# Slider values -> target weights (MakeHuman's factor products)


def _levels(x: float) -> dict[str, float]:
    return {"min": max(0.0, 1.0 - 2.0 * x), "average": 1.0 - abs(2.0 * x - 1.0), "max": max(0.0, 2.0 * x - 1.0)}


def _ages(a: float) -> dict[str, float]:
    if a < 0.5:
        young = max(0.0, 3.2 * (a - 0.1875))
        baby = max(0.0, 1.0 - 5.333 * a)
        child = max(0.0, min(1.0, 5.333 * a) - young)
        return {"baby": baby, "child": child, "young": young, "old": 0.0}
    old = 2.0 * a - 1.0
    return {"baby": 0.0, "child": 0.0, "young": 1.0 - old, "old": old}


def macro_weights(sliders: dict) -> dict[str, float]:
    """Weights of the ``macrodetails`` targets (paths relative to the targets folder) for slider values
    ``gender, age, muscle, weight, height, proportions`` in [0, 1] and ``race`` (three weights summing to 1)."""
    gender = {"female": 1.0 - sliders["gender"], "male": sliders["gender"]}
    age = _ages(sliders["age"])
    muscle = _levels(sliders["muscle"])
    weight = _levels(sliders["weight"])
    height = {"min": max(0.0, 1.0 - 2.0 * sliders["height"]), "max": max(0.0, 2.0 * sliders["height"] - 1.0)}
    prop = {"uncommon": max(0.0, 1.0 - 2.0 * sliders["proportions"]),
            "ideal": max(0.0, 2.0 * sliders["proportions"] - 1.0)}
    race = dict(zip(RACES, sliders["race"]))
    out: dict[str, float] = {}

    def put(name, w):
        if w > 1e-9:
            out[name] = out.get(name, 0.0) + w

    for g, wg in gender.items():
        for a, wa in age.items():
            for r, wr in race.items():
                put(f"macrodetails/{r}-{g}-{a}.target", wr * wg * wa)
            for m, wm in muscle.items():
                for w, ww in weight.items():
                    base = wg * wa * wm * ww
                    put(f"macrodetails/universal-{g}-{a}-{m}muscle-{w}weight.target", base)
                    if a == "young":
                        for h, wh in height.items():
                            put(f"macrodetails/height/{g}-young-{m}muscle-{w}weight-{h}height.target", base * wh)
                        for p, wp in prop.items():
                            put(f"macrodetails/proportions/{g}-young-{m}muscle-{w}weight-{p}proportions.target",
                                base * wp)
    return out


def local_modifiers(targets_dir: Path, groups: tuple[str, ...]) -> list[tuple[str, str | None]]:
    """Local modifiers whose target files exist: ``(file for negative weight or None, file for positive weight)``."""
    spec = targets_dir.parent / "modifiers" / "modeling_modifiers.json"
    out: list[tuple[str, str | None]] = []
    if spec.is_file():
        try:
            table = json.loads(spec.read_text())
        except (OSError, ValueError) as exc:
            raise FamilyError(f"{spec}: cannot read modifier definitions ({exc})") from None
        for group in table:
            name = group.get("group", "")
            if name not in groups:
                continue
            for mod in group.get("modifiers", []):
                target = mod.get("target")
                if not target:
                    continue
                if mod.get("min") and mod.get("max"):
                    lo = f"{name}/{target}-{mod['min']}.target"
                    hi = f"{name}/{target}-{mod['max']}.target"
                    if (targets_dir / lo).is_file() and (targets_dir / hi).is_file():
                        out.append((lo, hi))
                else:
                    single = f"{name}/{target}.target"
                    if (targets_dir / single).is_file():
                        out.append((None, single))
    else:
        # No definitions beside the targets: pair the ``-decr``/``-incr`` files found in the local folders.
        for group in groups:
            for hi in sorted((targets_dir / group).glob("*-incr.target")):
                lo = hi.with_name(hi.name[: -len("incr.target")] + "decr.target")
                if lo.is_file():
                    out.append((f"{group}/{lo.name}", f"{group}/{hi.name}"))
    return out


def sample_sliders(rng: np.random.Generator, sampling: FamilySampling) -> dict:
    """One draw of the macro sliders (plain floats, JSON-ready)."""
    u = lambda r: float(rng.uniform(*r))  # noqa: E731
    return {"gender": u(sampling.gender), "age": u(sampling.age), "muscle": u(sampling.muscle),
            "weight": u(sampling.weight), "height": u(sampling.height), "proportions": u(sampling.proportions),
            "race": [float(x) for x in rng.dirichlet(np.ones(len(RACES)))]}


# ---------------------------------------------------------------------------------------------------------------
# The family


class BodyFamily:
    """A base body and its targets folder; :meth:`body` builds body ``index`` of a seeded family.

    Body ``index`` depends only on ``(seed, index)``, so a family can be built in pieces, in parallel or resumed.
    """

    def __init__(self, base_obj: str | Path, targets_dir: str | Path, group: str = "body",
                 sampling: FamilySampling = FamilySampling()):
        self.targets_dir = Path(targets_dir)
        self.sampling = sampling
        if not self.targets_dir.is_dir():
            raise FamilyError(f"{self.targets_dir}: targets folder not found")
        if next(self.targets_dir.rglob("*.target"), None) is None:
            raise FamilyError(f"{self.targets_dir}: no MakeHuman .target files in this folder")
        missing = [p for p in macro_weights({"gender": 0.5, "age": 0.5, "muscle": 0.5, "weight": 0.5,
                                             "height": 0.6, "proportions": 0.6, "race": [1 / 3] * 3})
                   if not (self.targets_dir / p).is_file()]
        if missing:
            raise FamilyError(f"{self.targets_dir}: missing macro targets (e.g. {missing[0]}); point --targets at "
                              "MakeHuman's data/targets folder")
        self.base = _load_base(str(Path(base_obj).resolve()), group)
        if not self.base.has_uvs:
            raise MeshError(base_obj, f"group {group!r} has no UVs, so its bodies would carry no seam labels")
        src = np.asarray(self.base.metadata.get("source_vertex_ids", np.arange(self.base.n_vertices)))
        self._to_body = np.full(int(src.max()) + 1, -1, dtype=np.int64)
        self._to_body[src] = np.arange(len(src))
        self.locals = local_modifiers(self.targets_dir, sampling.local_groups)
        # Heights are those of the whole skin; other groups (helpers, garments) are not checked.
        self.check_height = group == "body"

    def _offset(self, rel: str) -> tuple[np.ndarray, np.ndarray]:
        rows, offsets = load_target(self.targets_dir / rel)
        ok = rows < len(self._to_body)
        body_rows = self._to_body[rows[ok]]
        keep = body_rows >= 0
        return body_rows[keep], offsets[ok][keep]

    def positions(self, weights: dict[str, float]) -> np.ndarray:
        """``(V, 3)`` base positions plus the weighted targets ``{relative path: weight}``."""
        out = self.base.vertices.copy()
        for rel, w in weights.items():
            rows, offsets = self._offset(rel)
            np.add.at(out, rows, w * offsets)
        return out

    def draw(self, seed: int, index: int) -> tuple[dict, dict[str, float]]:
        """Slider values and target weights of body ``index``."""
        rng = np.random.default_rng([int(seed), int(index)])
        sliders = sample_sliders(rng, self.sampling)
        weights = macro_weights(sliders)
        local = {}
        n = min(self.sampling.local_count, len(self.locals))
        for k in rng.choice(len(self.locals), size=n, replace=False) if n else []:
            lo, hi = self.locals[int(k)]
            w = float(rng.uniform(-self.sampling.local_strength, self.sampling.local_strength))
            if lo is None:
                w = abs(w)
            rel = hi if w >= 0 else lo
            local[rel] = abs(w)
        for rel, w in local.items():
            weights[rel] = weights.get(rel, 0.0) + w
        return {"sliders": sliders, "local": local}, weights

    def weights_of(self, params: dict) -> dict[str, float]:
        """The target weights of a body from its ``metadata["family"]`` (``seed``, ``index``, ``attempt``): the
        same body's targets in another family of the same targets folder and sampling (e.g. the whole base with
        its helpers, which garments and some proxies are fitted to: ``core.data.proxy``)."""
        return self.draw(int(params["seed"]), int(params["index"]) + 1_000_003 * int(params["attempt"]))[1]

    def body(self, seed: int, index: int, max_tries: int = 20) -> Mesh:
        """Body ``index`` of the family seeded ``seed``; redrawn (same stream) until its height is in range."""
        lo, hi = self.sampling.height_range
        for attempt in range(max_tries):
            params, weights = self.draw(seed, index + 1_000_003 * attempt)
            verts = self.positions(weights)
            if not np.isfinite(verts).all():
                raise FamilyError(f"{self.targets_dir}: body {index} has non-finite positions (bad target data)")
            height = float(np.ptp(verts[:, 1]))
            if lo <= height <= hi or not self.check_height:
                params = {"index": int(index), "seed": int(seed), "attempt": attempt, "height": height, **params}
                mesh = self.base.with_vertices(verts, name=f"mh_body_{index:03d}")
                mesh.metadata["family"] = params
                return mesh
        raise FamilyError(f"{self.targets_dir}: no body with height in {self.sampling.height_range} after "
                          f"{max_tries} draws (body {index}); loosen the sampling ranges")


@lru_cache(maxsize=4)
def _load_base(path: str, group: str) -> Mesh:
    return load_mesh(path, group=group)


def sample_bodies(base_obj: str | Path, targets_dir: str | Path, count: int, seed: int, group: str = "body",
                  sampling: FamilySampling = FamilySampling(), start: int = 0,
                  progress: ProgressCallback | None = None, cancel: CancelToken | None = None) -> list[Mesh]:
    """``count`` bodies (indices ``start .. start+count-1``) with the base group's topology, UVs and seams.

    Each mesh's ``metadata["family"]`` holds its slider values, local modifiers and height.
    """
    if count < 0:
        raise FamilyError(f"count must be >= 0, got {count}")
    family = BodyFamily(base_obj, targets_dir, group=group, sampling=sampling)
    out = []
    for i in range(start, start + count):
        if cancel is not None:
            cancel.raise_if_cancelled()
        out.append(family.body(seed, i))
        report(progress, "family", i - start + 1, count)
    return out


def write_family(out_dir: str | Path, base_obj: str | Path, targets_dir: str | Path, count: int, seed: int,
                 group: str = "body", sampling: FamilySampling = FamilySampling(),
                 progress: ProgressCallback | None = None, cancel: CancelToken | None = None) -> list[Path]:
    """Write ``count`` bodies as ``body_000.obj ...`` plus ``family.json`` (parameters of each body)."""
    out_dir = Path(out_dir)
    family = BodyFamily(base_obj, targets_dir, group=group, sampling=sampling)
    paths, records = [], []
    for i in range(count):
        if cancel is not None:
            cancel.raise_if_cancelled()
        mesh = family.body(seed, i)
        path = out_dir / f"body_{i:03d}.obj"
        # With its quads: the bodies keep MakeHuman's polygons (and so its polygon edge count).
        write_obj(path, mesh, group=group, header=f"GraphSeam MakeHuman family body {i} (seed {seed})", quads=True)
        paths.append(path)
        records.append({"file": path.name, **mesh.metadata["family"]})
        report(progress, "family", i + 1, count)
    atomic_write_json(out_dir / "family.json", {
        "schema_version": FAMILY_SCHEMA_VERSION, "base": str(base_obj), "targets": str(targets_dir),
        "group": group, "seed": int(seed), "count": int(count), "sampling": asdict(sampling), "bodies": records})
    return paths
