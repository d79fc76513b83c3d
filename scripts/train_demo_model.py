"""Train a seam model on the procedural demo family (the bundled default model until 2026-12-17).

The bundled model is now the MakeHuman model of ``scripts/train_default_model.py``; this script keeps the demo
recipe that ``bench.bench_default_model`` compares recipes with, and that trains in minutes on 2 cores.

Reproducible: the demo creatures, the split and the training are all seeded, and training runs a fixed number of
epochs (no wall-clock budget), so the same config gives the same weights on any machine with the same torch build.
The recipe is scripts/demo_model_config.json::

    {"demo": {"seed": S, "train": N, "val": M, "test": K}, "train": <TrainConfig JSON>, "tune": true}

With ``"tune": true`` the post-processing settings are then chosen on the validation creatures
(``core.seams.tuning``, what ``graphseam tune`` does) and stored in the model, so the app opens on them.

Usage (from the repository root; the same as ``python -m scripts.train_demo_model``)::

    python scripts/train_demo_model.py [--config scripts/demo_model_config.json] --out DIR

The recipe's ``"train"`` is ``core.learn.recipes.demo()`` (``graphseam train --recipe demo``), checked by
tests/bench/test_demo_model.py. ``bench.bench_default_model`` imports :func:`train_default` to compare recipes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if not __package__:  # run as a file (python scripts/train_demo_model.py): make the repository importable
    sys.path.insert(0, str(ROOT))

from core.seams import tuning as pp_tuning  # noqa: E402
from core.learn.checkpoint import save_model  # noqa: E402
from core.learn.config import TrainConfig  # noqa: E402
from core.data.demo import demo_family  # noqa: E402
from core.learn.metrics import confusion, rates, summed  # noqa: E402
from core.learn.predict import predict  # noqa: E402
from core.learn.training import train  # noqa: E402

DEFAULT_CONFIG = ROOT / "scripts" / "demo_model_config.json"


def demo_splits(demo: dict) -> tuple[list, list, list]:
    """The recipe's train / validation / test demo creatures as ``[(Mesh, seams)]``."""
    n_train, n_val, n_test = demo["train"], demo["val"], demo["test"]
    pairs = [(m, m.uv_seams.copy()) for m in demo_family(n_train + n_val + n_test, seed=demo["seed"])]
    return pairs[:n_train], pairs[n_train:n_train + n_val], pairs[n_train + n_val:]


def print_epoch(event) -> None:
    m = event.metrics
    print(f"epoch {event.done}/{event.total}: loss {m['loss']:.4f} val_loss {m.get('val_loss', float('nan')):.4f}"
          f" val TPR {m.get('val_tpr', 0):.4f} FPR {m.get('val_fpr', 0):.4f} F1 {m.get('val_f1', 0):.4f}",
          flush=True)


HISTORY_KEYS = ("loss", "val_loss", "val_f1")


def train_default(recipe: dict, progress=print_epoch, log=print, cancel=None):
    """Train (and, with ``recipe["tune"]``, tune) the default model of ``recipe``. Returns ``(model, metadata,
    (train, val, test) splits)``; the metadata holds the recipe, the training seconds, the held-out figures and
    every epoch's loss, validation loss and validation F1 (``history``: what a re-run must reproduce)."""
    config = TrainConfig.from_dict(recipe["train"])
    train_set, val_set, test_set = demo_splits(recipe["demo"])
    t = time.perf_counter()
    result = train(train_set, val_set, config, progress=progress, cancel=cancel)
    seconds = time.perf_counter() - t
    model = result.model
    test = rates(summed(confusion(s, predict(m, model) >= config.threshold) for m, s in test_set))
    metadata = {
        "description": "a seam model trained on the procedural demo family (core.data.demo) by "
                       "scripts/train_demo_model.py",
        "recipe": recipe,
        "training_seconds": round(seconds, 1),
        "test_meshes": [m.name for m, _ in test_set],
        "test_metrics": test,
        "history": [{k: h[k] for k in HISTORY_KEYS if k in h} for h in result.history],
    }
    log(f"best epoch {result.best_epoch} of {len(result.history)} ({result.stop_reason}), {seconds:.0f} s; "
        f"test TPR {test['tpr']:.4f} FPR {test['fpr']:.4f} F1 {test['f1']:.4f}")
    if recipe.get("tune"):
        t = time.perf_counter()
        tuned = pp_tuning.tune(val_set, [predict(m, model) for m, _ in val_set])
        if tuned.params is None:
            log("tuning: no setting meets the shell targets on the validation creatures; the model carries none")
        else:
            pp_tuning.carry(model, tuned.params, tuned.evidence())
            log(f"tuned on the validation creatures in {time.perf_counter() - t:.0f} s: "
                f"{pp_tuning.grid_key(tuned.params)}")
    model.metadata.update(metadata)
    return model, metadata, (train_set, val_set, test_set)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(DEFAULT_CONFIG))
    ap.add_argument("--out", required=True, help="the model folder to write")
    args = ap.parse_args()
    import torch
    torch.set_num_threads(2)
    model, _, _ = train_default(json.loads(Path(args.config).read_text()))
    save_model(args.out, model)
    size = sum(p.stat().st_size for p in Path(args.out).iterdir())
    print(f"wrote {args.out} ({size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
