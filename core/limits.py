"""Bounds on what GraphSeam reads from a file or a command line, and the checks that enforce them.

Every size a file can declare (a glTF buffer, the triangles a scene graph instances, the nesting of a JSON
document, a model's network) and every setting a model folder or a flag can carry has a range here, so that a
hostile or damaged input is one clear :class:`~core.errors.GraphSeamError` naming the field, never a hang, a
huge allocation or a traceback. The size limits are sized for real assets and can be raised through the
environment (``GRAPHSEAM_MAX_BUFFER_BYTES``, ``GRAPHSEAM_MAX_FACES``, ``GRAPHSEAM_MAX_NODE_VISITS``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from core.errors import GraphSeamError

MAX_BUFFER_BYTES = 1 << 30
"""Largest glTF buffer (external file or ``data:`` URI) read: 1 GiB; ``GRAPHSEAM_MAX_BUFFER_BYTES`` overrides."""
MAX_INSTANCED_FACES = 2_000_000
"""Largest number of triangles a glTF scene graph may place (instances x their triangles): 2 million, a large
game asset. Loading and checking a mesh takes about 0.6 KB per triangle at its peak, so this keeps a load within
2 GiB; ``GRAPHSEAM_MAX_FACES`` overrides."""
MAX_NODE_VISITS = 100_000
"""Largest number of node instances a glTF scene graph may expand to (a node shared by many parents counts once
per path to it)."""
MAX_GRAPH_DEPTH = 256
"""Deepest glTF node hierarchy."""
MAX_JSON_DEPTH = 100
"""Deepest nesting of arrays and objects in any JSON document GraphSeam reads."""
MAX_JSON_BYTES = 512 << 20
"""Largest JSON file (model config, seam label sidecar) read."""
MAX_WEIGHTS_BYTES = 1 << 30
"""Largest ``weights.pt`` of a model folder."""
MAX_MODEL_PARAMETERS = 50_000_000
"""Largest network a model folder may describe (parameters, counted before any tensor is allocated)."""
MAX_ORDERS = 16
"""Most endpoint orders a prediction may average over."""


def _env_limit(name: str, default: int) -> int:
    value = os.environ.get(name, "").strip()
    if not value:
        return default
    try:
        return max(int(value), 1)
    except ValueError:
        return default


def max_buffer_bytes() -> int:
    return _env_limit("GRAPHSEAM_MAX_BUFFER_BYTES", MAX_BUFFER_BYTES)


def max_instanced_faces() -> int:
    return _env_limit("GRAPHSEAM_MAX_FACES", MAX_INSTANCED_FACES)


def max_node_visits() -> int:
    return _env_limit("GRAPHSEAM_MAX_NODE_VISITS", MAX_NODE_VISITS)


def brief(value, limit: int = 48) -> str:
    """``repr(value)`` cut to about ``limit`` characters: what an error message may echo of a file's content."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def brief_text(text: str, limit: int = 300) -> str:
    """``text`` on one line, cut to ``limit`` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


@dataclass(frozen=True)
class Range:
    """The accepted values of one setting: ``kind`` ``"int"``, ``"float"`` or ``"bool"``; ``lo``/``hi`` bounds,
    excluded when ``lo_open``/``hi_open``; ``optional``: None is accepted too."""

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    optional: bool = False

    def describe(self) -> str:
        if self.kind == "bool":
            return "true or false"
        noun = "a whole number" if self.kind == "int" else "a number"
        if self.lo is not None and self.hi is not None:
            left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            if self.kind == "int" and self.lo == 1 and not self.lo_open:
                return f"a positive whole number up to {self.hi}"
            if self.kind == "int":
                return f"{noun} in {self.lo}..{self.hi}"
            return f"{noun} in {left}{self.lo:g}, {self.hi:g}{right}"
        if self.lo is not None:
            return f"{noun} {'>' if self.lo_open else '>='} {self.lo:g}"
        return noun

    def accepts(self, value) -> bool:
        if value is None:
            return self.optional
        if self.kind == "bool":
            return isinstance(value, bool)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if self.kind == "int" and not isinstance(value, int):
            return False
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        return self.hi is None or not (value > self.hi or (self.hi_open and value == self.hi))


def check_value(name: str, value, rng: Range, error: type[GraphSeamError] = GraphSeamError):
    """``value`` when ``rng`` accepts it, else ``error`` saying which field and what it must be."""
    if not rng.accepts(value):
        raise error(f"{name} must be {rng.describe()}{' or null' if rng.optional else ''}, got {brief(value)}")
    return value


def check_fields(data: dict, ranges: dict, prefix: str = "", error: type[GraphSeamError] = GraphSeamError) -> None:
    """Check every field of ``data`` that ``ranges`` knows (other fields are the reader's to judge)."""
    for name, rng in ranges.items():
        if name in data:
            check_value(prefix + name, data[name], rng, error)


_PROB = Range("float", 0.0, 1.0)
_SEED = Range("int", 0, 2 ** 32 - 1)

MODEL_RANGES = {
    "hidden": Range("int", 1, 4096), "layers": Range("int", 1, 64), "dual_seed": _SEED,
    "dropout": Range("float", 0.0, 1.0, hi_open=True), "gat_heads": Range("int", 1, 16),
    "gat_output_heads": Range("int", 1, 16), "attention_dropout": Range("float", 0.0, 1.0, hi_open=True),
    "gin_mlp_layers": Range("int", 1, 8),
}
"""``core.learn.config.ModelConfig``'s numeric fields."""

TRAIN_RANGES = {
    "max_epochs": Range("int", 1, 10 ** 7), "patience": Range("int", 1, 10 ** 7),
    "lr": Range("float", 0.0, 10.0, lo_open=True), "seam_weight": Range("float", 0.0, 1e6, lo_open=True),
    "seed": Range("int", 0, 2 ** 63 - 1), "batch_meshes": Range("int", 1, 100_000),
    "max_seconds": Range("float", 0.0, 1e9, lo_open=True, optional=True),
    "threshold": Range("float", 0.0, 1.0, lo_open=True, hi_open=True), "weight_decay": Range("float", 0.0, 1e3),
}
"""``core.learn.config.TrainConfig``'s numeric fields."""

POSTPROCESS_RANGES = {
    "threshold": _PROB, "skeleton_distance": Range("int", 0, 16), "min_shell_faces": Range("int", 0, 10 ** 9),
    "dst": Range("bool"), "dst_min_weight": Range("float", 0.0, 1.0, lo_open=True), "dst_keep_seams": Range("bool"),
    "nested": Range("bool"), "max_gap": Range("int", 0, 32),
    "gap_min_probability": Range("float", 0.0, 1.0, lo_open=True), "max_spur": Range("int", 0, 32),
    "spur_max_probability": _PROB, "scale_faces": Range("int", 0, 10 ** 9),
    "keep_small_above": Range("float", 0.0, 2.0),
}
"""``core.seams.postprocess.PostprocessParams``'s fields: what a model may carry and what a flag may ask for."""

FLAG_RANGES = {
    "--threshold": _PROB, "--skeleton-distance": POSTPROCESS_RANGES["skeleton_distance"],
    "--min-shell-faces": POSTPROCESS_RANGES["min_shell_faces"], "--max-gap": POSTPROCESS_RANGES["max_gap"],
    "--max-spur": POSTPROCESS_RANGES["max_spur"], "--orders": Range("int", 1, MAX_ORDERS),
    "--hidden": MODEL_RANGES["hidden"], "--layers": MODEL_RANGES["layers"],
    "--epochs": TRAIN_RANGES["max_epochs"], "--patience": TRAIN_RANGES["patience"],
    "--batch": TRAIN_RANGES["batch_meshes"], "--seed": TRAIN_RANGES["seed"],
    "--lr": TRAIN_RANGES["lr"], "--seam-weight": TRAIN_RANGES["seam_weight"],
    "--max-seconds": TRAIN_RANGES["max_seconds"], "--copies": Range("int", 1, 100_000),
    "--fraction": _PROB, "--faces": Range("int", 4, 10 ** 8), "--count": Range("int", 1, 100_000),
    "--workers": Range("int", 1, 256), "--std": Range("float", 0.0, 1e3), "--mean": Range("float", -1e3, 1e3),
}
"""The command-line flags with a numeric range (flag -> range)."""


def check_flags(args, flags=None) -> None:
    """Check the numeric flags of a parsed command line (``argparse.Namespace``) against :data:`FLAG_RANGES`;
    ``flags`` narrows the check to those flags. Flags not given (None) are skipped."""
    for flag in flags or FLAG_RANGES:
        value = getattr(args, flag.lstrip("-").replace("-", "_"), None)
        if value is not None:
            check_value(flag, value, FLAG_RANGES[flag])
