"""JSON round trips of small frozen settings dataclasses, with a schema version and strict field checks."""

from __future__ import annotations

from dataclasses import asdict, fields

from core.errors import GraphSeamError


def to_versioned_dict(settings, version: int) -> dict:
    """``{"schema_version": version, **fields}`` of a dataclass instance."""
    return {"schema_version": version, **asdict(settings)}


def from_versioned_dict(cls, data: dict, version: int, what: str):
    """Build ``cls`` from a dict written by :func:`to_versioned_dict`; unknown versions or fields are errors."""
    data = dict(data)
    found = data.pop("schema_version", version)
    if found != version:
        raise GraphSeamError(f"{what} schema_version {found} is not supported (expected {version})")
    unknown = set(data) - {f.name for f in fields(cls)}
    if unknown:
        raise GraphSeamError(f"unknown {what} field(s): {', '.join(sorted(unknown))}")
    return cls(**data)
