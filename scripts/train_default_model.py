"""Train GraphSeam's bundled default model, ``resources/models/default/``: the MakeHuman seam style.

The model learns the seams of MakeHuman's artist UV layout (hm08, CC0) from MH10000, the generated bodies of
``graphseam dataset mh10000`` (93 train, 3 validation, 3 test bodies of 10,000 faces), in the stages of
``core.learn.recipes.BUNDLED_STAGES``: ``tuned-deep`` (GraphSAGE-mean, 6 x 64) from scratch for 4800 s, then
``tuned-deep-ft-w1`` continuing it for 5000 s; each stage keeps its epoch of best validation F1. The
post-processing settings are then chosen on the 3 validation bodies (``core.seams.tuning``, what ``graphseam tune``
does) and carried by the model, so the app and the CLI open on them; the detection figures on the 3 test bodies are
recorded in the model's metadata. Stages are bounded by wall-clock time, so a re-run reproduces the recipe and
the data, not the last bits of the weights.

Usage (from the repository root; about 3 hours on 2 cores, minutes on a GPU)::

    python scripts/train_default_model.py [--dataset bench/data/mh10000] [--out resources/models/default]
                                          [--device auto]

``--adopt DIR`` packages a model already trained with these stages (as the shipped one was, by
``bench.exp_table1``: bench/models/README.md) instead of training: it checks the recipe, chooses the settings,
measures the test bodies and writes the model with its metadata, mesh paths made relative to the dataset.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if not __package__:  # run as a file: make the repository importable
    sys.path.insert(0, str(ROOT))

from core.data.datasets import build_mh10000, load_split  # noqa: E402
from core.errors import GraphSeamError  # noqa: E402
from core.learn import recipes  # noqa: E402
from core.learn.checkpoint import load_model, save_model  # noqa: E402
from core.learn.config import TrainConfig  # noqa: E402
from core.learn.metrics import confusion, rates, summed  # noqa: E402
from core.learn.predict import predict  # noqa: E402
from core.seams import tuning as pp_tuning  # noqa: E402

DATASET = ROOT / "bench" / "data" / "mh10000"
DESCRIPTION = ("GraphSeam's bundled default model: MakeHuman's artist seam style (hm08 UV layout), learned from the "
               "generated MH10000 bodies by scripts/train_default_model.py")


def stage_config(name: str, seconds: float, seed: int = 0) -> TrainConfig:
    """The TrainConfig of one stage: the named recipe with its wall-clock budget (``bench.exp_common.config_for``)."""
    return replace(recipes.recipe(name), max_seconds=float(seconds), max_epochs=1000, seed=seed)


def splits(dataset: Path) -> dict[str, list]:
    """``{split: [(Mesh, artist seams)]}`` of a built MH10000 (built first when ``dataset`` has no manifest)."""
    if not (dataset / "manifest.json").is_file():
        print(f"building MH10000 in {dataset} (about 4 minutes)", flush=True)
        build_mh10000(dataset, workers=2)
    return {s: [(m, m.uv_seams.copy()) for m in load_split(dataset, s)] for s in ("train", "val", "test")}


def train_stages(data: dict, seed: int = 0, device: str = "auto", log=print):
    """Train every stage of :data:`core.learn.recipes.BUNDLED_STAGES`, each from the one before."""
    from core.learn.training import train

    model = None
    for name, seconds in recipes.BUNDLED_STAGES:
        t = time.perf_counter()
        result = train(data["train"], data["val"], stage_config(name, seconds, seed), initial=model, device=device,
                       progress=lambda e: log(f"{name} epoch {e.done}: val F1 {e.metrics.get('val_f1', 0):.4f}"))
        model = result.model
        log(f"{name}: best epoch {result.best_epoch} of {len(result.history)}, {time.perf_counter() - t:.0f} s")
    return model


def check_recipe(model) -> None:
    """The model was trained by :data:`~core.learn.recipes.BUNDLED_STAGES` (the last stage's config, and the one
    before it recorded in ``fine_tuned_from``); a GraphSeamError otherwise."""
    (first, first_s), (last, last_s) = recipes.BUNDLED_STAGES
    meta = model.metadata
    seed = TrainConfig.from_dict(meta["train_config"]).seed
    if TrainConfig.from_dict(meta["train_config"]) != stage_config(last, last_s, seed):
        raise GraphSeamError(f"the model's last training is not the {last!r} stage of {last_s:g} s")
    before = meta.get("fine_tuned_from", {}).get("train_config")
    if before is None or TrainConfig.from_dict(before) != stage_config(first, first_s, seed):
        raise GraphSeamError(f"the model was not continued from a {first!r} stage of {first_s:g} s")


def relative(paths, dataset: Path) -> list[str]:
    """Mesh paths as ``mh10000/<split>/<file>`` (no machine's absolute path in a shipped model)."""
    return [f"mh10000/{Path(p).parent.name}/{Path(p).name}" for p in paths]


def finish(model, data: dict, dataset: Path, log=print):
    """Choose the post-processing settings on the validation bodies, measure the test bodies, write the metadata."""
    t = time.perf_counter()
    tuned = pp_tuning.tune(data["val"], [predict(m, model) for m, _ in data["val"]])
    if tuned.params is not None:
        pp_tuning.carry(model, tuned.params, tuned.evidence())
        log(f"post-processing chosen on the validation bodies in {time.perf_counter() - t:.0f} s: "
            f"{pp_tuning.grid_key(tuned.params)}")
    else:
        log("no post-processing setting meets the shell targets on the validation bodies; the model carries none")
    threshold = TrainConfig.from_dict(model.metadata["train_config"]).threshold
    test = rates(summed(confusion(s, predict(m, model) >= threshold) for m, s in data["test"]))
    meta = model.metadata
    for key in ("train_meshes", "val_meshes"):
        meta[key] = relative(meta.get(key, []), dataset)
    meta.get("fine_tuned_from", {})["train_meshes"] = relative(meta.get("fine_tuned_from", {}).get(
        "train_meshes", []), dataset)
    evidence = meta.get(pp_tuning.METADATA_KEY, {}).get("evidence", {})
    if "meshes" in evidence:
        evidence["meshes"] = relative(evidence["meshes"], dataset)
    meta.update(description=DESCRIPTION, recipe={"dataset": "mh10000", "stages": [
        {"recipe": n, "max_seconds": s} for n, s in recipes.BUNDLED_STAGES]},
        test_meshes=relative([m.name for m, _ in data["test"]], dataset), test_metrics=test)
    log(f"test bodies at threshold {threshold}: TPR {test['tpr']:.4f} FPR {test['fpr']:.5f} F1 {test['f1']:.4f}")
    return model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default=str(DATASET), help="the MH10000 folder (built there when absent)")
    ap.add_argument("--out", default=str(ROOT / "resources" / "models" / "default"), help="the model folder")
    ap.add_argument("--device", default="auto", help="auto, cpu or cuda (default auto)")
    ap.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    ap.add_argument("--adopt", help="a model folder already trained with these stages: package it, do not train")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(2)
    dataset = Path(args.dataset)
    data = splits(dataset)
    if args.adopt:
        model = load_model(args.adopt)
        check_recipe(model)
    else:
        model = train_stages(data, args.seed, args.device)
    save_model(args.out, finish(model, data, dataset))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
