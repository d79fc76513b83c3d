"""Shared pieces of the paper-experiment scripts (bench/exp_*.py): MH10000 splits, the named training recipes with a
budget, seam-detection figures, UV figures before/after post-processing.

Everything here calls the project's own functions (core.data.datasets, core.learn.recipes, core.learn.training,
core.learn.predict for the network alone, core.learn.metrics, core.pipeline for the post-processing,
core.seams.tuning's figures of an unwrap); nothing is re-implemented. Shapes: seams and probabilities are ``(E,)``
arrays over ``mesh.edges``. Tables are written by ``bench.common.write_table``.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.common import BENCH, BENCH_DATA, DATA
from core.learn import recipes
from core.learn.checkpoint import load_model, save_model
from core.learn.config import TrainConfig
from core.learn.metrics import best_tpr_at_fpr, confusion, rates, roc_points, summed
from core.learn.predict import predict
from core.learn.training import train
from core.pipeline import seams_from_probabilities
from core.seams.postprocess import PostprocessParams
from core.seams.tuning import FIGURE_OPTIONS, mean_figures, uv_figures  # noqa: F401  (the experiment scripts use them from here)

MH10000_DIR = BENCH_DATA / "mh10000"
MODELS_DIR = BENCH_DATA / "exp_models"
KEPT_MODELS_DIR = BENCH / "models"
"""The few experiment models committed with the repository (each a couple of hundred KB) so that the tables built on
them can be re-evaluated without training again; ``model_folder`` looks here after ``MODELS_DIR``."""
SHARED_DATA = DATA

# The paper's best seam detection (GraphSAGE-LSTM on CG10000, Table 1), as fractions.
PAPER_BEST = {"fpr": 0.0004, "tpr": 0.9856, "accuracy": 0.9990}

# UV options used for every distortion figure in these experiments (core.seams.tuning's): SLIM-refined, not packed
# (the figures are per-shell scaled, so packing does not change them).
UV_OPTIONS = FIGURE_OPTIONS


def pairs(meshes) -> list:
    """``[(mesh, mesh.uv_seams)]``: the artist's seams as labels."""
    return [(m, np.asarray(m.uv_seams, dtype=bool).copy()) for m in meshes]


def load_mh10000(dataset_dir: str | Path = MH10000_DIR) -> dict[str, list]:
    """The three splits of a built MH10000 as ``{split: [(Mesh, seams)]}`` (core.data.datasets.load_split)."""
    from core.data.datasets import load_split

    return {s: pairs(load_split(dataset_dir, s)) for s in ("train", "val", "test")}


def config_for(arch: str, max_seconds: float | None, max_epochs: int = 1000, seed: int = 0) -> TrainConfig:
    """The training settings behind ``--archs ARCH`` with a wall-clock budget: the named recipe of
    ``core.learn.recipes`` when ARCH is one (``fast``, ``tuned``, ``tuned-deep``, ``tuned-deep-ft``,
    ``tuned-deep-ft-w1``, ...), else the paper's setting for that architecture (``recipes.paper(ARCH)``)."""
    base = recipes.recipe(arch) if arch in recipes.RECIPES else recipes.paper(arch)
    return replace(base, max_seconds=max_seconds, max_epochs=max_epochs, seed=seed)


def recipe_name(arch: str) -> str:
    """How the tables name the settings ``config_for(arch, ...)`` uses."""
    return f"core.learn.recipes.recipe({arch!r})" if arch in recipes.RECIPES else "the paper settings"


def train_timed(train_set, val_set, config: TrainConfig, initial=None) -> tuple[object, dict]:
    """Train (from ``initial``'s weights when given, ``core.learn.training.train``); returns ``(model, facts)`` with epochs
    run, best epoch, stop reason and train seconds."""
    t = time.perf_counter()
    result = train(train_set, val_set, config, initial=initial)
    seconds = time.perf_counter() - t
    return result.model, {"epochs": len(result.history), "best_epoch": result.best_epoch,
                          "stop_reason": result.stop_reason, "train_seconds": seconds,
                          "train_meshes": len(train_set), "val_meshes": len(val_set)}


def model_folder(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """The folder of the experiment model ``name``: ``models_dir/name`` (bench/data/exp_models, git-ignored, where the
    scripts save what they train) when it holds a model, else the committed ``bench/models/name`` when that does,
    else ``models_dir/name`` (so that a missing model is reported under the folder it would be trained into)."""
    for folder in (Path(models_dir) / name, KEPT_MODELS_DIR / name):
        if (folder / "model.json").is_file():
            return folder
    return Path(models_dir) / name


def cached_model(name: str, train_set, val_set, config: TrainConfig, retrain: bool = False,
                 models_dir: Path | None = MODELS_DIR, any_config: bool = False, initial=None):
    """Train (or load a model this script trained before with the same config) and keep it in ``models_dir``.
    ``initial``: a model whose weights the training starts from (only when training).
    ``any_config``: load the cached model even if its training config differs from ``config`` (e.g. after a
    recipe in ``core.learn.recipes`` changed); its own config is in its metadata."""
    if models_dir is not None and not retrain:
        found = model_folder(name, models_dir)
        if (found / "model.json").is_file():
            model = load_model(found)
            facts = model.metadata.get("exp_facts")
            if facts and (any_config or model.metadata.get("train_config") == config.to_dict()):
                return model, dict(facts, cached=True)
    model, facts = train_timed(train_set, val_set, config, initial=initial)
    if models_dir is not None:
        model.metadata["exp_facts"] = facts
        save_model(Path(models_dir) / name, model)
    return model, dict(facts, cached=False)


class Ensemble:
    """Several trained models whose seam probabilities are averaged (edge by edge). Only the experiment scripts
    use it; ``features`` and ``metadata`` are the first member's, for the tables' "as trained" notes."""

    def __init__(self, models: list):
        if not models:
            raise ValueError("an ensemble needs at least one model")
        self.models = list(models)
        self.features = self.models[0].features
        self.metadata = self.models[0].metadata

    def predict(self, mesh, orders: int = 1) -> np.ndarray:
        return np.mean([predict(mesh, m, orders=orders) for m in self.models], axis=0).astype(np.float32)

    def facts(self) -> dict:
        """Training facts of the members side by side (epochs and kept epochs joined by '+', seconds summed)."""
        fs = [m.metadata.get("exp_facts") or {"epochs": m.metadata.get("epochs_run", "?"),
                                               "best_epoch": m.metadata.get("best_epoch", "?"),
                                               "train_meshes": len(m.metadata.get("train_meshes", []))}
              for m in self.models]
        return {"epochs": "+".join(str(f.get("epochs", "?")) for f in fs),
                "best_epoch": "+".join(str(f.get("best_epoch", "?")) for f in fs),
                "train_seconds": sum(f.get("train_seconds", 0.0) for f in fs),
                "train_meshes": fs[0].get("train_meshes", 0), "members": len(fs), "cached": True}


def probabilities(model, test_set, orders: int = 1) -> list[np.ndarray]:
    """Seam probabilities of each mesh (``orders``: endpoint orders averaged, ``core.learn.predict.predict``)."""
    if isinstance(model, Ensemble):
        return [model.predict(m, orders) for m, _ in test_set]
    return [predict(m, model, orders=orders) for m, _ in test_set]


def detection(test_set, probs: list[np.ndarray], threshold: float = 0.5) -> dict:
    """Micro FPR/TPR/accuracy/precision/F1 (fractions) at ``threshold`` over the test meshes, plus per-mesh F1 and
    the best ROC point with FPR <= the paper's best FPR (pooled edges)."""
    counts = [confusion(s, p >= threshold) for (_, s), p in zip(test_set, probs)]
    out = rates(summed(counts))
    out["per_mesh_f1"] = [rates(c)["f1"] for c in counts]
    roc = best_tpr_at_fpr(np.concatenate([s for _, s in test_set]), np.concatenate(probs), PAPER_BEST["fpr"])
    out["roc_tpr_at_paper_fpr"] = roc["tpr"]
    out["roc_threshold"] = roc["threshold"]
    return out


def best_f1_threshold(truth_list, probs_list) -> float:
    """The threshold (an edge is a seam when its probability is >= it) with the highest F1 over the pooled edges
    of the given meshes: chosen on validation meshes, then applied unchanged to the test meshes."""
    truth = np.concatenate([np.asarray(t, dtype=bool) for t in truth_list])
    prob = np.concatenate([np.asarray(p, dtype=np.float64) for p in probs_list])
    tp, fp, thr = roc_points(truth, prob)
    f1 = 2 * tp / (tp + fp + truth.sum())
    return float(thr[int(np.argmax(f1))])


def beats_paper(r: dict) -> bool:
    """FPR no higher, TPR and accuracy no lower than the paper's best (fractions)."""
    return r["fpr"] <= PAPER_BEST["fpr"] and r["tpr"] >= PAPER_BEST["tpr"] and r["accuracy"] >= PAPER_BEST["accuracy"]


def bpp_app(test_set, probs, params: PostprocessParams = PostprocessParams()) -> tuple[dict, dict, list]:
    """Mean UV figures before post-processing (the thresholded seams) and after (``postprocess`` with ``params``),
    over the test meshes; also the per-mesh (bpp, app) rows. ``app["detection"]`` holds the micro FPR/TPR/...
    of the post-processed seams against the truth."""
    per, counts = [], []
    for (mesh, truth), p in zip(test_set, probs):
        stages = seams_from_probabilities(mesh, p, params)  # the pipeline's post-processing, step by step
        final = stages["ends"]
        counts.append(confusion(truth, final))
        per.append((uv_figures(mesh, stages["threshold"], params.min_shell_faces),
                    uv_figures(mesh, final, params.min_shell_faces)))
    app = mean_figures([a for _, a in per])
    app["detection"] = rates(summed(counts))  # the post-processed seams against the artist's, edge by edge
    return mean_figures([b for b, _ in per]), app, per


def artist_figures(test_set, min_shell_faces: int = PostprocessParams().min_shell_faces) -> dict:
    """The artist's seams through the same unwrap, averaged over the test meshes."""
    return mean_figures([uv_figures(m, s, min_shell_faces) for m, s in test_set])
