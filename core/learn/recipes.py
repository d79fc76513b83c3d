"""Named training recipes: the settings behind every model the project ships or reports, in one table.

``graphseam train --recipe NAME``, the app's one-click retrain, ``scripts/train_*_model.py`` and the bench
scripts all take their :class:`~core.learn.config.TrainConfig` from here by name, so a figure in
``bench/results/`` and the model a user trains with the same name come from the same settings.

=================  ==========================================================================================
name               what it is
=================  ==========================================================================================
``paper``          the paper's setting for an architecture (3 x 64, seam weight 100, Adam 5e-4, patience 50)
``fast``           the benchmarked quick-train recipe behind ``--arch fast`` (GraphSAGE-mean 3 x 32, 120 s)
``tuned``          the long-run MH10000 recipe (3 x 64, Fourier positions, edge direction, cosine, F1-kept)
``tuned-deep``     ``tuned`` with 6 convolutions
``tuned-deep-ft``  continuing a ``tuned-deep`` model: a second half cosine from lr 2e-3
``tuned-deep-ft-w1``  the same with seam weight 1 (the network that beats the paper's detection)
``bundled``        the bundled model's last stage (``resources/models/default``, ``scripts/train_default_model.py``):
                   ``tuned-deep-ft-w1``, continuing a ``tuned-deep`` model on MH10000
``demo``           the demo-family model's (``scripts/train_demo_model.py``): ``tuned`` at 6 x 32 over 80 epochs
``retrain``        the app's one-click retrain: ``fast`` bounded to about two minutes
=================  ==========================================================================================

Importing this module does not import torch.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from core.errors import GraphSeamError
from core.learn.config import ARCHITECTURES, FeatureConfig, ModelConfig, TrainConfig

PAPER_FEATURES = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"))
FAST_FEATURES = FeatureConfig(vertex=("position", "normal", "gaussian_curvature"), edge=("dihedral", "length_ratio"))
TUNED_FEATURES = FeatureConfig(vertex=("position_fourier", "normal", "gaussian_curvature"),
                               edge=("dihedral", "length_ratio", "direction"))


def paper(arch: str = "sage-lstm") -> TrainConfig:
    """The paper's setting for ``arch``: 3 layers x 64, seam weight 100, Adam lr 5e-4, patience 50, and the
    paper's features (normalized position, normal, Gaussian curvature)."""
    return TrainConfig(features=PAPER_FEATURES, model=ModelConfig(arch=arch))


def fast() -> TrainConfig:
    """The quick-retrain recipe behind ``--arch fast``, chosen by ``bench/bench_fast_default.py`` (evidence in
    ``bench/results/fast_default_candidates.md`` and ``docs/learning.md``): GraphSAGE-mean 3 x 32 (the cheapest
    aggregation per epoch; at the same 240 CPU-second budget the 32-wide network ran 26 epochs to the 64-wide one's
    11 and reached F1 77 % vs 60 %, and it predicts a 10k-face mesh in 47 ms cold), the paper's vertex features
    plus the dihedral angle and the edge length ratio, lr 1e-2 and seam weight 10 (the paper's 5e-4 / 100 needs
    many more epochs than a 2-minute budget allows), one mesh per step, and a 120 s wall-clock budget."""
    return TrainConfig(features=FAST_FEATURES, model=ModelConfig(arch="fast", hidden=32, layers=3),
                       lr=1e-2, seam_weight=10.0, patience=50, max_epochs=1000, max_seconds=120.0, batch_meshes=1)


def tuned(seam_weight: float = 2.0, dropout: float = 0.2, layers: int = 3, hidden: int = 64) -> TrainConfig:
    """The long-run recipe (docs/experiments.md): GraphSAGE-mean 3 x 64 on the fast features plus the edge
    direction and Fourier positions, Adam lr 5e-3 falling along a half cosine over the budget, dropout 0.2 before
    each convolution, seam weight 2, the kept epoch chosen by validation F1 (patience off: the schedule and the
    budget end the run). Seam weight and dropout were chosen among three 93-body runs by validation F1
    (bench/results/exp_table1_tuned.md)."""
    return TrainConfig(features=TUNED_FEATURES,
                       model=ModelConfig(arch="sage-mean", hidden=hidden, layers=layers, dropout=dropout),
                       lr=5e-3, seam_weight=seam_weight, lr_schedule="cosine", select_by="val_f1", patience=1000)


def tuned_deep() -> TrainConfig:
    """``tuned`` with 6 convolutions instead of 3: each edge sees seams 6 edges away instead of 3, which is what
    the tuned model's remaining errors (2-5 edge detours one ring beside a true seam) need to be told apart."""
    return tuned(layers=6)


def tuned_deep_ft(seam_weight: float = 2.0) -> TrainConfig:
    """Continuing a trained 6-layer model (``--init MODEL``): a second half cosine from lr 2e-3 (two fifths of the
    first run's peak, so the start does not undo what the first run learned)."""
    return replace(tuned(layers=6, seam_weight=seam_weight), lr=2e-3)


def tuned_deep_ft_w1() -> TrainConfig:
    """``tuned-deep-ft`` with seam weight 1: both classes weigh alike, which moves the 0.5 threshold towards
    fewer false seams."""
    return tuned_deep_ft(seam_weight=1.0)


def tuned_deep_ft_mix() -> TrainConfig:
    """``tuned-deep-ft-w1`` continued at half its peak rate (lr 1e-3): the bundled model's third stage, on MH10000
    plus MHMIX (``core.data.mh_mixed``: the MakeHuman proxies and the full-resolution body), which teaches the
    style at 3,000-27,000 faces without undoing what the 10,000-face stages learned."""
    return replace(tuned_deep_ft_w1(), lr=1e-3)


BUNDLED_STAGES = (("tuned-deep", 4800.0, "mh10000"), ("tuned-deep-ft-w1", 5000.0, "mh10000"),
                  ("tuned-deep-ft-mix", 3600.0, "mh10000+mhmix"))
"""How ``scripts/train_default_model.py`` trains the bundled model: each ``(recipe, seconds, data)`` stage continues
from the one before (the first from scratch), each bounded by its wall-clock budget, on MH10000 alone or with
MHMIX (``core.data.mh_mixed``) added to its training and validation meshes."""


def bundled() -> TrainConfig:
    """The bundled model's last stage (:data:`BUNDLED_STAGES`): ``tuned-deep-ft-mix``; fine-tuning from the bundled
    model with it continues the bundled model's own training."""
    return tuned_deep_ft_mix()


def demo() -> TrainConfig:
    """The demo-family model's recipe (``scripts/train_demo_model.py``, ``bench/results/default_model.md``): the
    tuned recipe at 6 x 32 over a fixed 80 epochs of the demo creatures (the bundled model until 2026-12-17)."""
    return replace(tuned(layers=6, hidden=32), max_epochs=80, patience=80)


RETRAIN_BOUNDS = {"max_epochs": 60, "patience": 15, "max_seconds": 120.0}
"""What bounds the one-click retrain so that it takes about two minutes."""


FEW_SHOT_LR = 3e-3
"""The fine-tuning learning rate of :func:`few_shot` (``bench/results/few_shot_select.md``)."""


def few_shot() -> TrainConfig:
    """Fine-tuning a trained model on a few labelled meshes of a new style (the default of ``graphseam train`` and
    of the one-click retrain): the bundled model's network and features, a half cosine from lr
    :data:`FEW_SHOT_LR`, seam weight 1, the kept epoch chosen by validation F1 (by the training loss without
    validation meshes), one mesh per step, a 60 s wall-clock budget (``bench/bench_few_shot.py``)."""
    return replace(tuned_deep_ft_w1(), lr=FEW_SHOT_LR, max_seconds=60.0, max_epochs=1000, patience=1000)


def few_shot_for(initial, **changes) -> TrainConfig:
    """:func:`few_shot` with the features and network of the model ``initial`` (which it fine-tunes), and
    ``changes`` on top."""
    return replace(few_shot(), features=initial.features, model=initial.config, **changes)


def retrain_for(initial=None, **changes) -> TrainConfig:
    """The one-click retrain's settings (the app's and the Blender add-on's): fine-tuning the active model
    ``initial`` with :func:`few_shot_for`, or with no model :func:`retrain` from scratch; ``changes`` on top."""
    return few_shot_for(initial, **changes) if initial is not None else replace(retrain(), **changes)


def retrain() -> TrainConfig:
    """The app's one-click retrain: :func:`fast`, bounded by :data:`RETRAIN_BOUNDS`."""
    return replace(fast(), **RETRAIN_BOUNDS)


@dataclass(frozen=True)
class Recipe:
    """A named recipe: ``build(arch)`` gives its TrainConfig (``arch`` only matters to recipes that take one)."""

    name: str
    factory: Callable[..., TrainConfig]
    takes_arch: bool = False

    def build(self, arch: str | None = None) -> TrainConfig:
        if self.takes_arch:
            return self.factory(arch or "sage-lstm")
        config = self.factory()
        if arch is not None and arch != config.model.arch:
            config = replace(config, model=replace(config.model, arch=arch))
        return config

    @property
    def summary(self) -> str:
        return (self.factory.__doc__ or "").strip().split("\n")[0]


RECIPES: dict[str, Recipe] = {r.name: r for r in (
    Recipe("paper", paper, takes_arch=True), Recipe("fast", fast), Recipe("tuned", tuned),
    Recipe("tuned-deep", tuned_deep), Recipe("tuned-deep-ft", tuned_deep_ft),
    Recipe("tuned-deep-ft-w1", tuned_deep_ft_w1),
    Recipe("tuned-deep-ft-mix", tuned_deep_ft_mix), Recipe("bundled", bundled), Recipe("demo", demo),
    Recipe("retrain", retrain), Recipe("few-shot", few_shot))}


def recipe(name: str, arch: str | None = None) -> TrainConfig:
    """The TrainConfig of recipe ``name`` (optionally with another architecture); a clear error for unknown names."""
    if name not in RECIPES:
        raise GraphSeamError(f"unknown recipe {name!r}; choose one of {', '.join(RECIPES)}")
    if arch is not None and arch not in ARCHITECTURES:
        raise GraphSeamError(f"unknown architecture {arch!r}; choose one of {', '.join(ARCHITECTURES)}")
    return RECIPES[name].build(arch)


def for_arch(arch: str) -> TrainConfig:
    """What ``graphseam train --arch ARCH`` gives without ``--recipe``: ``fast`` for ``fast``, else the paper's
    setting for that architecture."""
    return fast() if arch == "fast" else paper(arch)
