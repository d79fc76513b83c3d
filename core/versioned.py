"""Versioned JSON of small frozen settings dataclasses, and the one JSON-plain conversion of core.

Every settings object GraphSeam saves (the learning configs, the post-processing and unwrap settings) is written as
``{"schema_version": N, **fields}`` and read back strictly: another version, a field this GraphSeam does not
know, or a value the dataclass refuses is one :class:`~core.errors.GraphSeamError` (or the caller's subclass)
naming what was being read. :func:`json_ready` turns numpy values, tuples and non-finite floats into what
:mod:`json` writes as plain, valid JSON; reports and settings both go through it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, fields

import numpy as np

from core.errors import GraphSeamError

SCHEMA_KEY = "schema_version"


def to_versioned_dict(settings, version: int) -> dict:
    """``{"schema_version": version, **fields}`` of a dataclass instance (nested dataclasses as dicts, tuples as
    lists, numpy scalars as Python numbers; non-finite floats are kept, so the settings read back equal)."""
    return {SCHEMA_KEY: version, **json_ready(asdict(settings), nonfinite_to_none=False)}


def check_version(data, version: int, what: str, error: type[GraphSeamError] = GraphSeamError) -> dict:
    """The fields of ``data`` (a dict from :func:`to_versioned_dict`) without its ``schema_version``, which must be
    ``version`` (a missing one counts as ``version``). Raises ``error`` when ``data`` is not a dict or has another
    version."""
    if not isinstance(data, dict):
        raise error(f"{what}: expected a JSON object, got {type(data).__name__}")
    found = data.get(SCHEMA_KEY, version)
    if found != version:
        raise error(f"{what}: schema_version {found!r} is not supported (this GraphSeam reads {version})")
    return {k: v for k, v in data.items() if k != SCHEMA_KEY}


def build_settings(cls, data: dict, what: str, error: type[GraphSeamError] = GraphSeamError):
    """``cls(**data)``, with unknown fields and arguments the dataclass rejects (a ``TypeError``) raised as
    ``error`` naming ``what``; the dataclass's own validation errors pass through unchanged."""
    unknown = sorted(set(data) - {f.name for f in fields(cls)})
    if unknown:
        raise error(f"{what}: unknown field(s) {', '.join(unknown)}")
    try:
        return cls(**data)
    except TypeError as exc:
        raise error(f"{what}: {exc}") from None


def from_versioned_dict(cls, data: dict, version: int, what: str, error: type[GraphSeamError] = GraphSeamError):
    """Build ``cls`` from a dict written by :func:`to_versioned_dict`; another version, unknown fields or
    arguments ``cls`` rejects raise ``error`` (:func:`check_version`, :func:`build_settings`)."""
    return build_settings(cls, check_version(data, version, what, error), what, error)


def json_ready(obj, nonfinite_to_none: bool = True):
    """A JSON-ready copy of ``obj``: numpy scalars and arrays become Python numbers and lists, tuples lists, dict
    keys strings, and non-finite floats ``None`` (JSON has no NaN: a report must stay valid JSON; with
    ``nonfinite_to_none=False`` they are kept as floats). Other values are returned as they are."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v, nonfinite_to_none) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v, nonfinite_to_none) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist(), nonfinite_to_none)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) or not nonfinite_to_none else None
    return obj
