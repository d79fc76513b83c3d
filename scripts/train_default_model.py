"""Train the bundled default seam model on the demo family into resources/models/default/.

Reproducible: the demo creatures, the split and the training are all seeded, and training runs a fixed number of
epochs (no wall-clock budget), so the same config gives the same weights on any machine with the same torch build.
The recipe is scripts/default_model_config.json::

    {"demo": {"seed": S, "train": N, "val": M, "test": K}, "train": <TrainConfig JSON>}

Usage::

    python scripts/train_default_model.py [--config scripts/default_model_config.json] [--out resources/models/default]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.checkpoint import save_model  # noqa: E402
from core.config import TrainConfig  # noqa: E402
from core.demo import demo_family  # noqa: E402
from core.metrics import confusion, rates, summed  # noqa: E402
from core.predict import predict  # noqa: E402
from core.training import train  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "scripts" / "default_model_config.json"))
    ap.add_argument("--out", default=str(ROOT / "resources" / "models" / "default"))
    args = ap.parse_args()
    import torch
    torch.set_num_threads(2)
    recipe = json.loads(Path(args.config).read_text())
    demo, config = recipe["demo"], TrainConfig.from_dict(recipe["train"])
    n_train, n_val, n_test = demo["train"], demo["val"], demo["test"]
    meshes = demo_family(n_train + n_val + n_test, seed=demo["seed"])
    pairs = [(m, m.uv_seams.copy()) for m in meshes]
    train_set, val_set, test_set = pairs[:n_train], pairs[n_train:n_train + n_val], pairs[n_train + n_val:]

    def show(event):
        m = event.metrics
        print(f"epoch {event.done}/{event.total}: loss {m['loss']:.4f} val_loss {m.get('val_loss', float('nan')):.4f}"
              f" val TPR {m.get('val_tpr', 0):.4f} FPR {m.get('val_fpr', 0):.4f} F1 {m.get('val_f1', 0):.4f}",
              flush=True)

    t = time.perf_counter()
    result = train(train_set, val_set, config, progress=show)
    seconds = time.perf_counter() - t
    test = rates(summed(confusion(s, predict(m, result.model) >= config.threshold) for m, s in test_set))
    metadata = {
        "description": "GraphSeam's bundled default model, trained on the procedural demo family "
                       "(core.demo) by scripts/train_default_model.py",
        "recipe": recipe,
        "training_seconds": round(seconds, 1),
        "test_meshes": [m.name for m, _ in test_set],
        "test_metrics": test,
    }
    save_model(args.out, result.model, metadata)
    size = sum(p.stat().st_size for p in Path(args.out).iterdir())
    print(f"best epoch {result.best_epoch} of {len(result.history)} ({result.stop_reason}), {seconds:.0f} s; "
          f"test TPR {test['tpr']:.4f} FPR {test['fpr']:.4f} F1 {test['f1']:.4f}; wrote {args.out} ({size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
