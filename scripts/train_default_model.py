"""Train GraphSeam's bundled default model, ``resources/models/default/``: the MakeHuman seam style.

The model learns the seams of MakeHuman's artist UV layout (hm08, CC0) from MH10000, the generated bodies of
``graphseam dataset mh10000`` (93 train, 3 validation, 3 test bodies of 10,000 faces), and MHMIX
(``core.data.mh_mixed``: the MakeHuman proxies fitted to the same bodies, at full resolution and decimated, and the
full-resolution body), in the stages of ``core.learn.recipes.BUNDLED_STAGES``: ``tuned-deep`` (GraphSAGE-mean,
6 x 64) from scratch for 4800 s and ``tuned-deep-ft-w1`` continuing it for 5000 s on MH10000, then
``tuned-deep-ft-mix`` continuing that for 3600 s on MH10000 plus MHMIX; each stage keeps its epoch of best
validation F1. The post-processing settings are then chosen on the validation meshes (``core.seams.tuning``, what
``graphseam tune`` does) and carried by the model, so the app and the CLI open on them; the detection figures on the
3 MH10000 test bodies are recorded in the model's metadata. Stages are bounded by wall-clock time, so a re-run
reproduces the recipe and the data, not the last bits of the weights.

Usage (from the repository root; about 4 hours on 2 cores, much less on a GPU)::

    python scripts/train_default_model.py [--dataset bench/data/mh10000] [--mix bench/data/mhmix]
                                          [--out resources/models/default] [--device auto]

``--continue-from DIR`` starts from a model trained by the first stages of this recipe (checked) and runs the rest
(the shipped model: the two-stage model of 2026-12-17 continued by the third stage). ``--adopt DIR`` packages a
model already trained with every stage instead of training: it checks the recipe, chooses the settings, measures
the test bodies and writes the model with its metadata, mesh paths made relative to the datasets.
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
from core.data.mh_mixed import build_mix  # noqa: E402
from core.errors import GraphSeamError  # noqa: E402
from core.learn import recipes  # noqa: E402
from core.learn.checkpoint import load_model, save_model  # noqa: E402
from core.learn.config import TrainConfig  # noqa: E402
from core.learn.metrics import confusion, rates, summed  # noqa: E402
from core.learn.predict import predict  # noqa: E402
from core.seams import tuning as pp_tuning  # noqa: E402
from core.seams.postprocess import PostprocessParams  # noqa: E402

DATASET = ROOT / "bench" / "data" / "mh10000"
MIX = ROOT / "bench" / "data" / "mhmix"
DESCRIPTION = ("GraphSeam's bundled default model: MakeHuman's artist seam style (hm08 UV layout), learned from the "
               "generated MH10000 bodies and MHMIX (the MakeHuman proxies and the full-resolution body fitted to the "
               "same bodies) by scripts/train_default_model.py")


def stage_config(name: str, seconds: float, seed: int = 0) -> TrainConfig:
    """The TrainConfig of one stage: the named recipe with its wall-clock budget (``bench.exp_common.config_for``)."""
    return replace(recipes.recipe(name), max_seconds=float(seconds), max_epochs=1000, seed=seed)


def splits(dataset: Path, mix: Path | None = None) -> dict[str, list]:
    """``{split: [(Mesh, artist seams)]}`` of a built MH10000 and, with ``mix``, ``{"mix-" + split: ...}`` of MHMIX
    (each built first when its folder has no manifest)."""
    if not (dataset / "manifest.json").is_file():
        print(f"building MH10000 in {dataset} (about 4 minutes)", flush=True)
        build_mh10000(dataset, workers=2)
    out = {s: [(m, m.uv_seams.copy()) for m in load_split(dataset, s)] for s in ("train", "val", "test")}
    if mix is not None:
        if not (mix / "manifest.json").is_file():
            print(f"building MHMIX in {mix} (about 2 minutes)", flush=True)
            build_mix(mix)
        out.update({f"mix-{s}": [(m, m.uv_seams.copy()) for m in load_split(mix, s)] for s in ("train", "val")})
    return out


def stage_data(data: dict, where: str, split: str) -> list:
    """The meshes of ``split`` a stage trains or validates on: MH10000's, plus MHMIX's for ``mh10000+mhmix``."""
    return data[split] + (data[f"mix-{split}"] if where == "mh10000+mhmix" else [])


def say(text: str) -> None:
    print(text, flush=True)


def train_stages(data: dict, seed: int = 0, device: str = "auto", log=say, model=None, start: int = 0):
    """Train the stages of :data:`core.learn.recipes.BUNDLED_STAGES` from ``start`` on, each from the one before
    (the first from ``model``, None: from scratch)."""
    from core.learn.training import train

    for name, seconds, where in recipes.BUNDLED_STAGES[start:]:
        t = time.perf_counter()
        result = train(stage_data(data, where, "train"), stage_data(data, where, "val"),
                       stage_config(name, seconds, seed), initial=model, device=device,
                       progress=lambda e: log(f"{name} epoch {e.done}: val F1 {e.metrics.get('val_f1', 0):.4f} "
                                              f"loss {e.metrics.get('loss', 0):.4f}"))
        model = result.model
        log(f"{name}: best epoch {result.best_epoch} of {len(result.history)}, {time.perf_counter() - t:.0f} s")
    return model


def stages_run(model) -> int:
    """How many stages of :data:`~core.learn.recipes.BUNDLED_STAGES`, from the first, trained ``model``: its last
    training and each it was fine-tuned from, back to a from-scratch one, must be those stages in order; a
    GraphSeamError otherwise (a model of another recipe)."""
    chain, meta = [], model.metadata
    while meta is not None:
        chain.append(TrainConfig.from_dict(meta["train_config"]))
        meta = meta.get("fine_tuned_from")
    chain.reverse()
    seed = chain[-1].seed
    if len(chain) > len(recipes.BUNDLED_STAGES):
        raise GraphSeamError(f"the model has {len(chain)} stages of training, the recipe {len(recipes.BUNDLED_STAGES)}")
    for config, (name, seconds, _where) in zip(chain, recipes.BUNDLED_STAGES):
        if config != stage_config(name, seconds, seed):
            raise GraphSeamError(f"the model's training is not the recipe's stage {name!r} of {seconds:g} s")
    return len(chain)


def check_recipe(model) -> None:
    """The model was trained by every stage of :data:`~core.learn.recipes.BUNDLED_STAGES`; a GraphSeamError
    otherwise."""
    done = stages_run(model)
    if done != len(recipes.BUNDLED_STAGES):
        name = recipes.BUNDLED_STAGES[done][0]
        raise GraphSeamError(f"the model stops before the recipe's stage {name!r}")


def relative(paths) -> list[str]:
    """Mesh paths as ``mh10000/<split>/<file>`` or ``mhmix/<split>/<file>`` (MH10000's files are ``mh_*.obj``): no
    machine's absolute path in a shipped model."""
    return [f"{'mh10000' if Path(p).name.startswith('mh_') else 'mhmix'}/{Path(p).parent.name}/{Path(p).name}"
            for p in paths]


TUNE_GRID = {"distances": (0,)}
"""The post-processing grid the bundled model's settings are chosen from: every threshold, Steiner-tree mode and
seam-ends mode of ``core.seams.tuning``, skeleton distance 0 (distances 2 and 3 were never chosen for the 6 x 64
MH10000 networks: ``bench/results/exp_pp_sweep_x48ft_tuned-deep-ft-w1.md``). Each grid point flattens every tuning
mesh at final quality, about 10 s for a 27k-face proxy."""


TUNE_BASE = PostprocessParams(scale_faces=10000, max_gap=3, gap_min_probability=0.01, keep_small_above=0.8)
"""The post-processing fields the grid does not vary: sizes meant for a 10k-face body and scaled to each mesh
(``PostprocessParams.scale_faces``), seam gaps of up to 3 such edges closed when their geometric mean probability
is at least 0.01, and small shells the model is sure of (0.8) kept. Chosen on the 21 validation meshes of MH10000
and MHMIX by their post-processed shell counts, at the threshold and Steiner-tree mode the model carried then (0.3,
keeping the seams): 20 of 21 within 20 % of the artist's, against 13 of 21 with the sizes in edges
(docs/postprocess.md, "Sizes that scale with the mesh")."""


def tuning_meshes(data: dict) -> list:
    """The validation meshes the settings are chosen on: MH10000's 3 bodies and, with MHMIX, the 6 meshes of its
    first validation body (the 5 proxies and the body at full resolution), so that each grid point takes about a
    minute rather than the 18 MHMIX validation meshes' four."""
    val = list(data["val"])
    mix = data.get("mix-val", [])
    if mix:
        first = Path(mix[0][0].name).stem.split("_")[-1]
        val += [pair for pair in mix if Path(pair[0].name).stem.split("_")[-1] == first]
    return val


def reference(model, data: dict):
    """The familiarity reference of the last stage's meshes (training then validation), what its training run
    attaches (``core.learn.training``)."""
    from core.learn.familiarity import build

    last = recipes.BUNDLED_STAGES[-1][2]
    return build([m for m, _ in stage_data(data, last, "train") + stage_data(data, last, "val")], model)


def finish(model, data: dict, log=say):
    """Choose the post-processing settings on :func:`tuning_meshes`, measure the MH10000 test bodies, write the
    metadata."""
    if model.familiarity is None:
        model.familiarity = reference(model, data)
    t = time.perf_counter()
    val = tuning_meshes(data)
    tuned = pp_tuning.tune(val, [predict(m, model) for m, _ in val], base=TUNE_BASE, **TUNE_GRID,
                           progress=lambda e: log(f"tuning: grid point {e.done} of {e.total}"))
    log(f"labels: {tuned.labelled}")
    for key, figures in tuned.figures.items():
        log(f"{key}: {figures}")
    if tuned.params is not None:
        pp_tuning.carry(model, tuned.params, tuned.evidence())
        log(f"post-processing chosen on {len(val)} validation meshes in {time.perf_counter() - t:.0f} s: "
            f"{pp_tuning.grid_key(tuned.params)}")
    else:
        log("no post-processing setting meets the shell targets on the validation meshes; the model carries none")
    threshold = TrainConfig.from_dict(model.metadata["train_config"]).threshold
    test = rates(summed(confusion(s, predict(m, model) >= threshold) for m, s in data["test"]))
    meta = model.metadata
    stage = meta
    while stage is not None:
        for key in ("train_meshes", "val_meshes"):
            if key in stage:
                stage[key] = relative(stage[key])
        stage = stage.get("fine_tuned_from")
    evidence = meta.get(pp_tuning.METADATA_KEY, {}).get("evidence", {})
    if "meshes" in evidence:
        evidence["meshes"] = relative(evidence["meshes"])
    meta.update(description=DESCRIPTION, recipe={"dataset": "mh10000+mhmix", "stages": [
        {"recipe": n, "max_seconds": s, "data": w} for n, s, w in recipes.BUNDLED_STAGES]},
        test_meshes=relative([m.name for m, _ in data["test"]]), test_metrics=test)
    log(f"test bodies at threshold {threshold}: TPR {test['tpr']:.4f} FPR {test['fpr']:.5f} F1 {test['f1']:.4f}")
    return model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", default=str(DATASET), help="the MH10000 folder (built there when absent)")
    ap.add_argument("--mix", default=str(MIX), help="the MHMIX folder (built there when absent)")
    ap.add_argument("--out", default=str(ROOT / "resources" / "models" / "default"), help="the model folder")
    ap.add_argument("--device", default="auto", help="auto, cpu or cuda (default auto)")
    ap.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    ap.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    how = ap.add_mutually_exclusive_group()
    how.add_argument("--continue-from", help="a model trained by this recipe's first stages: run the rest")
    how.add_argument("--adopt", help="a model folder already trained with every stage: package it, do not train")
    how.add_argument("--add-familiarity", action="store_true",
                     help="only give the model in --out its familiarity reference (core.learn.familiarity) from "
                          "the last stage's training and validation meshes, the weights and settings unchanged")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    data = splits(Path(args.dataset), Path(args.mix))
    if args.add_familiarity:
        model = load_model(args.out)
        check_recipe(model)
        model.familiarity = reference(model, data)
        save_model(args.out, model)
        print(f"wrote the familiarity reference of {args.out} ({model.familiarity.meshes} meshes, "
              f"{model.familiarity.edges} edges)")
        return 0
    if args.adopt:
        model = load_model(args.adopt)
        check_recipe(model)
    elif args.continue_from:
        model = load_model(args.continue_from)
        model = train_stages(data, args.seed, args.device, model=model, start=stages_run(model))
    else:
        model = train_stages(data, args.seed, args.device)
    save_model(args.out, finish(model, data))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
