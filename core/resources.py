"""Where the files shipped with GraphSeam are: the ``resources`` package (package data of the wheel and of an
editable install alike)."""

from __future__ import annotations

from pathlib import Path

DEFAULT_MODEL = "default"


def resources_dir() -> Path:
    """The folder of the installed ``resources`` package."""
    import resources

    return Path(resources.__file__).resolve().parent


def bundled_model_dir(name: str = DEFAULT_MODEL) -> Path:
    """The folder of a bundled model (``resources/models/NAME``), whether it exists or not."""
    return resources_dir() / "models" / name


FIRST_LAUNCH = "female_generic_10k.obj"


def first_launch_mesh() -> Path:
    """The character the app opens when no mesh is named (``resources/first_launch/``, made by
    ``scripts/make_first_launch.py`` from a CC0 MakeHuman proxy; its PROVENANCE.md is beside it)."""
    return resources_dir() / "first_launch" / FIRST_LAUNCH
