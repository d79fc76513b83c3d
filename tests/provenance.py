"""Parse the per-file statistics tables of ../shared/data/*/PROVENANCE.md."""

from __future__ import annotations

import re
from pathlib import Path

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def provenance_rows(data_dir: Path = DATA):
    """Yield ``(path, group, row)`` for every file listed in a statistics table; ``row`` maps column -> text."""
    for prov in sorted(data_dir.glob("*/PROVENANCE.md")):
        header = None
        for line in prov.read_text().splitlines():
            if not line.startswith("|"):
                header = None
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells[0] == "file" and any("seam edges / edges" in c for c in cells):
                header = cells
                continue
            if header is None or set(cells[0]) <= {"-", ":"}:
                continue
            row = dict(zip(header, cells))
            name = row["file"]
            group = None
            m = re.match(r"(\S+)\s+\[g (\S+)\]", name)
            if m:
                name, group = m.group(1), m.group(2)
            yield prov.parent / name, group, row


def expected_counts(row: dict) -> dict:
    seams, edges = re.match(r"(\d+)\s*/\s*(\d+)", row["seam edges / edges (value-based)"]).groups()
    return {
        "seam_edges": int(seams),
        "polygon_edges": int(edges),
        "boundary_edges": int(row["boundary edges"]),
        "shells": int(row["UV shells"]),
        "nonmanifold_edges": int(re.match(r"(\d+)", row["non-manifold edges (>2 faces)"]).group(1)),
        "components": int(row["mesh components"]),
    }
