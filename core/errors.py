"""Errors raised where input enters GraphSeam.

Every message names the offending file (when there is one) and says what is wrong, so the CLI can print it
as-is and the GUI can show it in a dialog.
"""

from __future__ import annotations

import warnings
from pathlib import Path


class GraphSeamError(ValueError):
    """Base class for user-facing errors."""


class MeshError(GraphSeamError):
    """A mesh file (or in-memory mesh) that cannot be used: ``"<file>: <problem>"``."""

    def __init__(self, path: str | Path | None, problem: str):
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)


class ModelError(GraphSeamError):
    """A model directory or checkpoint that cannot be loaded."""


class MeshRepairWarning(UserWarning):
    """Input was repaired on load; the message says what changed."""


def warn_repair(path: str | Path | None, what: str) -> None:
    prefix = f"{path}: " if path else ""
    warnings.warn(prefix + what, MeshRepairWarning, stacklevel=3)
