"""``graphseam train DATA... --out MODEL_DIR``: train a seam model on labelled meshes."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from core.cli.learning_data import load_labelled, short_name, split_holdout
from core.cli.progressbar import ProgressBar
from core.errors import GraphSeamError
from core.learn import recipes
from core.learn.config import ARCHITECTURES, DUAL_KINDS, LR_SCHEDULES, SELECT_BY, ConfigError, TrainConfig


def register(sub) -> None:
    p = sub.add_parser("train", help="train a seam model on meshes with UV maps (or seam label sidecars)")
    p.add_argument("data", nargs="+", help="mesh files or folders (searched recursively)")
    p.add_argument("--val", nargs="+", help="validation meshes (default: hold out the last 20%% of DATA)")
    p.add_argument("--recipe", choices=tuple(recipes.RECIPES), help=recipe_help())
    p.add_argument("--arch", choices=ARCHITECTURES, default=None,
                   help="network of a --from-scratch run (default: fast, the benchmarked quick-retrain recipe; with "
                        "--recipe or --config: that recipe with this network)")
    p.add_argument("--config", help="TrainConfig JSON file (the flags below override it)")
    p.add_argument("--epochs", type=int, help="maximum epochs")
    p.add_argument("--patience", type=int, help="early-stopping patience in epochs (default 50)")
    p.add_argument("--lr", type=float, help="Adam learning rate")
    p.add_argument("--seam-weight", type=float, help="cross-entropy weight of the seam class")
    p.add_argument("--lr-schedule", choices=LR_SCHEDULES,
                   help="learning rate over the run: constant (default) or a half cosine down to 0")
    p.add_argument("--select-by", choices=SELECT_BY,
                   help="validation figure that picks the kept epoch: val_loss (default, lowest) or val_f1 (highest)")
    p.add_argument("--dual", choices=DUAL_KINDS, help="dual graph (default line)")
    p.add_argument("--hidden", type=int, help="hidden width")
    p.add_argument("--layers", type=int, help="graph convolution layers")
    p.add_argument("--batch", type=int, help="meshes per optimizer step")
    p.add_argument("--max-seconds", type=float,
                   help="stop after the epoch that crosses this wall time (default: the recipe's; fine-tuning: "
                        f"{recipes.few_shot().max_seconds:g} s; fast: {recipes.fast().max_seconds:g} s)")
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--group", help="OBJ group to take from every file (e.g. body)")
    p.add_argument("--init", help="model folder whose weights training starts from (fine-tuning): its features and "
                                  "network are kept, so --arch, --hidden, --layers and --dual cannot be given "
                                  "(default: the bundled model, unless --from-scratch)")
    p.add_argument("--from-scratch", action="store_true",
                   help="train a new network from random weights (the --arch, --recipe or --config one; default "
                        "--arch fast) instead of fine-tuning the bundled model")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto",
                   help="where to train: auto (default: the GPU when torch sees one, else the CPU), cpu or cuda")
    p.add_argument("--workers", type=int,
                   help="train data-parallel on this many Ray workers of one CPU each (needs the batch extra; every "
                        "step averages the workers' gradients: docs/batch.md); default: one process")
    p.add_argument("--address", help="an existing Ray cluster for --workers (e.g. 127.0.0.1:6379); default: Ray "
                                     "started in this process")
    p.add_argument("--out", required=True, help="model folder to write (replaced atomically if it exists)")
    p.set_defaults(func=run)


RECIPE_HELP = {"paper": "the paper's 3 x 64 setting for --arch", "fast": "the quick-retrain default",
               "tuned": "the long-run GraphSAGE-mean 3 x 64", "tuned-deep": "tuned with 6 layers",
               "tuned-deep-ft": "continue a 6-layer --init model", "tuned-deep-ft-w1": "tuned-deep-ft, seam weight 1",
               "bundled": "the bundled model's last stage (tuned-deep-ft-mix)",
               "tuned-deep-ft-mix": "the bundled model's third stage", "few-shot": "the fine-tuning default",
               "demo": "the demo-family model's 6 x 32", "retrain": "the app's one-click retrain"}


def recipe_help() -> str:
    """``--recipe``'s help: every recipe of ``core.learn.recipes`` with a few words (its docstring's first sentence
    is too long for a help line)."""
    names = ", ".join(f"{name} ({RECIPE_HELP.get(name) or r.summary.split(':')[0]})"
                      for name, r in recipes.RECIPES.items())
    return f"named training recipe (core.learn.recipes): {names}; default: the defaults of --arch"


def build_config(args, default: TrainConfig | None = None) -> TrainConfig:
    """The TrainConfig a command line asks for: ``--config``, else ``--recipe``, else ``default`` (None: the
    architecture's defaults, ``core.learn.recipes.for_arch``), then the flags."""
    if args.config and args.recipe:
        raise GraphSeamError("give --recipe or --config, not both")
    if args.config:
        try:
            config = TrainConfig.from_json(Path(args.config).read_text(encoding="utf-8"))
        except OSError as exc:
            raise GraphSeamError(f"{args.config}: cannot read config ({exc.strerror})") from None
        except json.JSONDecodeError as exc:
            raise GraphSeamError(f"{args.config}: not valid JSON ({exc})") from None
        except ConfigError as exc:
            raise GraphSeamError(f"{args.config}: {exc}") from None
        if args.arch is not None:
            config = replace(config, model=replace(config.model, arch=args.arch))
    elif args.recipe:
        config = recipes.recipe(args.recipe, args.arch)
    else:
        config = default if default is not None else recipes.for_arch(args.arch or "fast")
    model_changes = {k: v for k, v in (("dual", args.dual), ("hidden", args.hidden), ("layers", args.layers))
                     if v is not None}
    changes = {k: v for k, v in (("max_epochs", args.epochs), ("patience", args.patience), ("lr", args.lr),
                                 ("seam_weight", args.seam_weight), ("batch_meshes", args.batch),
                                 ("max_seconds", args.max_seconds), ("seed", args.seed),
                                 ("lr_schedule", args.lr_schedule), ("select_by", args.select_by))
               if v is not None}
    if model_changes:
        changes["model"] = replace(config.model, **model_changes)
    return replace(config, **changes) if changes else config


NETWORK_FLAGS = ("--arch", "--hidden", "--layers", "--dual")


def network_flags(args) -> list[str]:
    """The flags given that name a network (which fine-tuning keeps)."""
    return [flag for flag in NETWORK_FLAGS if getattr(args, flag[2:]) is not None]


def fine_tune_config(args, initial, init: str) -> TrainConfig:
    """The TrainConfig of fine-tuning ``initial`` (the folder ``init``): :func:`core.learn.recipes.few_shot_for`
    (or ``--recipe`` / ``--config``) with the flags, keeping ``initial``'s features and network. Flags that would
    change the network are an error, and so is a ``--config`` whose features or network differ (checked before any
    mesh is loaded)."""
    from core.learn.training import check_initial

    given = network_flags(args)
    if given:
        raise GraphSeamError(f"--init {init}: fine-tuning keeps that model's network; drop {', '.join(given)}")
    config = build_config(args, recipes.few_shot_for(initial))
    if args.recipe:
        config = replace(config, features=initial.features, model=initial.config)
    try:
        check_initial(initial, config)
    except GraphSeamError as exc:
        raise GraphSeamError(f"--init {init}: {exc}") from None
    return config


def starting_point(args) -> tuple[TrainConfig, object, str | None]:
    """``(config, initial model or None, its folder)``: ``--init MODEL``, else ``--from-scratch`` (no model), else
    the bundled model. A network flag without ``--from-scratch`` or ``--init`` is refused: it cannot be
    fine-tuned into the bundled model's network."""
    from core.learn.checkpoint import load_model

    if args.from_scratch:
        if args.init:
            raise GraphSeamError("give --init or --from-scratch, not both")
        return build_config(args), None, None
    if not args.init and (args.config or network_flags(args)):
        named = (["--config"] if args.config else []) + network_flags(args)
        raise GraphSeamError(f"{', '.join(named)} names a new network, but training fine-tunes the bundled model by "
                             f"default: add --from-scratch to train that network from random weights")
    if args.init:
        init = args.init
    else:
        from core.resources import bundled_model_dir

        init = str(bundled_model_dir())
    initial = load_model(init)
    return fine_tune_config(args, initial, init), initial, init


def run(args) -> int:
    distributed = args.workers is not None or args.address is not None
    if distributed and args.device == "cuda":
        raise GraphSeamError("--workers trains on CPU workers: drop --device cuda")
    config, initial, init = starting_point(args)
    with ProgressBar(enabled=False if args.quiet else None) as bar:
        data = load_labelled(args.data, args.group, "training", progress=bar)
        if args.val:
            train_set, val_set = data, load_labelled(args.val, args.group, "validation", progress=bar)
        else:
            train_set, val_set = split_holdout(data)
            if not args.quiet:
                if val_set:
                    print(f"no --val given: holding out {len(val_set)} of {len(data)} meshes for validation "
                          f"({', '.join(short_name(m.name) for m, _ in val_set)})", file=sys.stderr)
                else:
                    print("no --val given and only one mesh: training without validation (the training loss "
                          "selects the best epoch)", file=sys.stderr)
        from core.learn.checkpoint import save_model

        if distributed:
            from core.learn.distributed import train_distributed

            result = train_distributed(train_set, val_set, config, workers=args.workers or 2, address=args.address,
                                       progress=bar, initial=initial)
        else:
            from core.learn.training import train

            result = train(train_set, val_set, config, progress=bar, initial=initial, device=args.device)
    metadata = {"created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "training_seconds": round(result.seconds, 3)}
    save_model(args.out, result.model, metadata)
    best = result.best
    summary = ", ".join(f"{k} {best[k]:.4f}" for k in ("loss", "val_loss", "val_tpr", "val_fpr", "val_f1")
                        if k in best)
    start = f" from {init}" if initial is not None else ""
    print(f"trained {args.recipe or config.model.arch}{start} on {len(train_set)} "
          f"mesh(es) in {result.seconds:.1f} s: "
          f"{len(result.history)} epoch(s), stopped by {result.stop_reason}; best epoch {result.best_epoch}"
          f"{': ' + summary if summary else ''}; saved to {args.out}")
    if result.stop_reason == "time_budget":
        print(f"stopped at its time budget of {config.max_seconds:g} s (--max-seconds); to train on from here: "
              f"graphseam train {' '.join(args.data)} --init {args.out} --out NEW_MODEL [--max-seconds S]")
    return 0
