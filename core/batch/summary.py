"""The end of a batch: ``summary.json`` (everything), ``summary.csv`` (one row per asset) and ``summary.html`` (a
static page for the engineer's review: each asset's UV map thumbnail, coloured by area distortion, and its figures
in a table that sorts by any column on a click; inline JavaScript, no network). All written atomically.
"""

from __future__ import annotations

import csv
import html
import io
import json
import math

from core.batch.assets import Layout, write_file
from core.versioned import json_ready

SUMMARY_SCHEMA_VERSION = 1
COLUMNS = ("name", "status", "faces", "shells", "flips", "seams", "area_distortion", "angle_distortion",
           "seam_length", "utilization", "f1", "wall_s", "peak_rss_mb", "attempts", "error", "input")
"""The columns of ``summary.csv`` and of the HTML table (``f1``: the seams against the mesh's own labels)."""


def asset_figures(row: dict) -> dict:
    """The table row of one manifest row: its figures from the report, ``None`` where there are none."""
    rep = row.get("report") or {}
    labels = rep.get("against_labels") or {}
    out = {key: row.get(key) for key in ("name", "status", "wall_s", "peak_rss_mb", "attempts", "error", "input")}
    for key in ("faces", "shells", "flips", "seams", "area_distortion", "angle_distortion", "seam_length",
                "utilization"):
        out[key] = rep.get(key)
    out["f1"] = labels.get("f1")
    return out


def summary_document(result, options) -> dict:
    batch = {"out": str(result.out), "model": str(options.model), "format": options.format,
             "quality": options.quality, "seconds": round(result.seconds, 3), **result.counts, "ray": result.ray}
    return json_ready({"schema_version": SUMMARY_SCHEMA_VERSION, "batch": batch, "workers": result.workers,
                       "assets": result.rows})


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        figures = asset_figures(row)
        writer.writerow({k: "" if figures.get(k) is None else _plain(figures[k]) for k in COLUMNS})
    return buf.getvalue()


def _plain(value):
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return value


_STYLE = """body{font:14px system-ui,sans-serif;margin:1.5em;background:#f6f6f4;color:#222}
table{border-collapse:collapse;background:#fff}th,td{padding:4px 8px;border-bottom:1px solid #ddd;text-align:right}
th{cursor:pointer;position:sticky;top:0;background:#e8e8e4;user-select:none}th:hover{background:#d8d8d0}
td.t,th.t{text-align:left}td.err{color:#a00;text-align:left;max-width:32em}tr.failed{background:#fff0f0}
img{width:128px;height:128px;image-rendering:pixelated;display:block}.legend span{padding:2px 8px;color:#fff}"""
_SCRIPT = """document.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){
var tb=th.closest('table').tBodies[0],rows=Array.from(tb.rows),up=th.dataset.dir!=='up';
document.querySelectorAll('th').forEach(function(h){h.dataset.dir='';});th.dataset.dir=up?'up':'down';
rows.sort(function(a,b){var x=a.cells[i].dataset.v,y=b.cells[i].dataset.v,nx=parseFloat(x),ny=parseFloat(y);
var r=(!isNaN(nx)&&!isNaN(ny))?nx-ny:(isNaN(nx)&&!isNaN(ny))?1:(!isNaN(nx)&&isNaN(ny))?-1:x.localeCompare(y);
return up?r:-r;});rows.forEach(function(r){tb.appendChild(r);});});});"""


def _cell(key: str, value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return f'<td data-v="" class="{"t" if key in ("name", "status", "error", "input") else ""}">-</td>'
    shown = f"{value:.4g}" if isinstance(value, float) else str(value)
    cls = "err" if key == "error" else "t" if key in ("name", "status", "input") else ""
    return f'<td data-v="{html.escape(str(value))}" class="{cls}">{html.escape(shown)}</td>'


def html_text(rows: list[dict], document: dict, layout: Layout) -> str:
    batch = document["batch"]
    head = "".join(f'<th class="{"t" if k in ("name", "status", "error", "input") else ""}">{k}</th>'
                   for k in COLUMNS)
    body = []
    for row in rows:
        figures = asset_figures(row)
        thumb = (row.get("outputs") or {}).get("thumbnail")
        img = (f'<a href="{html.escape(thumb)}"><img src="{html.escape(thumb)}" alt="UV map of '
               f'{html.escape(row["name"])}" loading="lazy"></a>' if thumb and row.get("status") == "done" else "")
        body.append(f'<tr class="{html.escape(str(row.get("status")))}"><td data-v="">{img}</td>'
                    + "".join(_cell(k, figures.get(k)) for k in COLUMNS) + "</tr>")
    title = f"GraphSeam batch: {batch['assets']} assets, {batch['done'] + batch['skipped_done']} with a map"
    legend = ('<p class="legend">Thumbnails: faces coloured by area distortion, log2(a/A) from '
              '<span style="background:#3b4cc0">shrunk x0.5</span><span style="background:#999">kept</span>'
              '<span style="background:#b40426">grown x2</span>, flipped faces '
              '<span style="background:#ffd600;color:#000">yellow</span>. Click a column to sort.</p>')
    facts = html.escape(f"model {batch['model']}; format {batch['format']}; {batch['done']} done, "
                        f"{batch['failed']} failed, {batch['skipped_done'] + batch['skipped_failed']} skipped "
                        f"this run; {batch['seconds']} s")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1><p>{facts}</p>{legend}"
            f'<table><thead><tr><th data-v="">map</th>{head}</tr></thead><tbody>\n' + "\n".join(body)
            + f"\n</tbody></table><script>{_SCRIPT}</script></body></html>\n")


def write_summary(layout: Layout, result, options) -> None:
    """Write the three summary files of ``result`` (a :class:`~core.batch.runner.BatchResult`) into the root."""
    document = summary_document(result, options)
    write_file(layout.root / "summary.json", json.dumps(document, indent=1) + "\n")
    write_file(layout.root / "summary.csv", csv_text(result.rows))
    write_file(layout.root / "summary.html", html_text(result.rows, document, layout))
