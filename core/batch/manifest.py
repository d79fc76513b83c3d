"""The batch manifest: ``DIR/manifest.sqlite``, one row per asset and one per run.

Only the driver writes it (workers return their results to the driver), each change in one transaction, so a
killed worker never leaves it half-written and a killed driver leaves at worst assets marked ``running``, which the
next run redoes. A second batch on the same folder is refused while one is running (an exclusive ``flock`` on the
file). Schema (``SCHEMA_VERSION`` in table ``meta``)::

    assets(name TEXT PRIMARY KEY      -- the stem of the asset's files in DIR (core.batch.assets)
           input TEXT UNIQUE          -- the input file, resolved
           input_hash, settings_hash  -- sha256 hex (core.batch.assets.input_hash, settings_hash)
           status                     -- pending | running | done | failed
           attempts INTEGER           -- attempts in the last run that processed it (retries included)
           error TEXT                 -- why it failed (one line, naming the file), else NULL
           worker TEXT                -- host:pid of the worker of the last attempt
           started, finished REAL     -- unix times of the last attempt
           wall_s REAL                -- driver time from dispatch to its files and row written
           seconds TEXT               -- JSON: the timed stages (load, predict, postprocess, unwrap, export, ...)
           peak_rss_mb REAL           -- the worker's peak resident memory during the asset
           outputs TEXT               -- JSON: {map, report, thumbnail} relative to DIR
           report TEXT                -- JSON: the pipeline's report
           writes INTEGER             -- times its files were written for these hashes (1 when done)
           run_id INTEGER)            -- the run that last processed it
    runs(id INTEGER PRIMARY KEY, started, finished REAL, command, address TEXT, workers INTEGER,
         settings_hash TEXT, counts TEXT)  -- counts: JSON {done, failed, skipped, ...}
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sqlite3
import time
from dataclasses import dataclass, field
from pathlib import Path

from core.batch.assets import unique_name
from core.errors import GraphSeamError

SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS assets (
    name TEXT PRIMARY KEY, input TEXT NOT NULL UNIQUE, input_hash TEXT NOT NULL, settings_hash TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('pending', 'running', 'done', 'failed')),
    attempts INTEGER NOT NULL DEFAULT 0, error TEXT, worker TEXT, started REAL, finished REAL, wall_s REAL,
    seconds TEXT, peak_rss_mb REAL, outputs TEXT, report TEXT, writes INTEGER NOT NULL DEFAULT 0, run_id INTEGER);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, started REAL NOT NULL, finished REAL, command TEXT, address TEXT,
    workers INTEGER, settings_hash TEXT, counts TEXT);
"""
JSON_COLUMNS = ("seconds", "outputs", "report")


@dataclass(frozen=True)
class Asset:
    """One asset to process: its name in DIR, its input file and the hash of that file."""

    name: str
    input: str
    input_hash: str


@dataclass
class Plan:
    """What a run does: ``todo`` (new, changed, unfinished or, with ``retry_failed``, failed assets), and the names
    skipped because they are done or failed for the same hashes."""

    todo: list = field(default_factory=list)
    done: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    names: list = field(default_factory=list)
    """Every asset of the batch, in input order (what the summary lists)."""


class Manifest:
    """An open manifest (use as a context manager). Raises :class:`GraphSeamError` when another batch holds it or
    it is not a GraphSeam manifest."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._lock)
            raise GraphSeamError(f"{self.path}: another batch is running on this folder") from None
        try:
            self.db = sqlite3.connect(self.path, timeout=30, isolation_level=None)
            self.db.row_factory = sqlite3.Row
            self.db.executescript(_SCHEMA)
            self._check_version()
        except sqlite3.DatabaseError as exc:
            self.close()
            raise GraphSeamError(f"{self.path}: not a batch manifest ({exc})") from None

    def _check_version(self) -> None:
        row = self.db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        if row is None:
            with self.db:
                self.db.execute("BEGIN IMMEDIATE")
                self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?), ('created', ?)",
                                (str(SCHEMA_VERSION), str(time.time())))
        elif row[0] != str(SCHEMA_VERSION):
            raise GraphSeamError(f"{self.path}: manifest schema_version {row[0]} is not supported "
                                 f"(this GraphSeam reads {SCHEMA_VERSION}); use another output folder")

    def close(self) -> None:
        db = getattr(self, "db", None)
        if db is not None:
            db.close()
            self.db = None
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _write(self, sql: str, args=()) -> None:
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            self.db.execute(sql, args)

    # --- planning ------------------------------------------------------------------------------------------------

    def plan(self, inputs: list[tuple[Path, str]], settings: str, root: Path, retry_failed: bool = False) -> Plan:
        """Decide what to do with every ``(input file, input hash)`` of a batch writing to ``root`` with the
        settings hash ``settings``, registering new inputs (as ``pending``, with a unique name)."""
        rows = {r["input"]: dict(r) for r in self.db.execute("SELECT * FROM assets")}
        taken = {r["name"] for r in rows.values()}
        plan = Plan()
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            for path, digest in inputs:
                row = rows.get(str(path))
                if row is None:
                    name = unique_name(path, taken)
                    taken.add(name)
                    self.db.execute("INSERT INTO assets (name, input, input_hash, settings_hash, status) "
                                    "VALUES (?, ?, ?, ?, 'pending')", (name, str(path), digest, settings))
                    row = {"name": name, "status": "pending", "input_hash": digest, "settings_hash": settings}
                same = row["input_hash"] == digest and row["settings_hash"] == settings
                plan.names.append(row["name"])
                if same and row["status"] == "done" and _files_present(root, row.get("outputs")):
                    plan.done.append(row["name"])
                elif same and row["status"] == "failed" and not retry_failed:
                    plan.failed.append(row["name"])
                else:
                    if not same:
                        self.db.execute("UPDATE assets SET input_hash = ?, settings_hash = ?, status = 'pending', "
                                        "writes = 0 WHERE name = ?", (digest, settings, row["name"]))
                    plan.todo.append(Asset(row["name"], str(path), digest))
        return plan

    # --- runs ----------------------------------------------------------------------------------------------------

    def start_run(self, command: str, address: str, workers: int, settings: str) -> int:
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            cur = self.db.execute("INSERT INTO runs (started, command, address, workers, settings_hash) "
                                  "VALUES (?, ?, ?, ?, ?)", (time.time(), command, address, workers, settings))
        return int(cur.lastrowid)

    def finish_run(self, run_id: int, counts: dict) -> None:
        self._write("UPDATE runs SET finished = ?, counts = ? WHERE id = ?", (time.time(), json.dumps(counts), run_id))

    # --- assets --------------------------------------------------------------------------------------------------

    def mark_running(self, name: str, attempt: int, worker: str, run_id: int) -> None:
        self._write("UPDATE assets SET status = 'running', attempts = ?, worker = ?, started = ?, finished = NULL, "
                    "run_id = ? WHERE name = ?", (attempt, worker, time.time(), run_id, name))

    def record_done(self, name: str, result: dict, outputs: dict, wall_s: float) -> None:
        self._write("UPDATE assets SET status = 'done', error = NULL, worker = ?, finished = ?, wall_s = ?, "
                    "seconds = ?, peak_rss_mb = ?, outputs = ?, report = ?, writes = writes + 1 WHERE name = ?",
                    (result.get("worker"), time.time(), wall_s, json.dumps(result.get("seconds", {})),
                     result.get("peak_rss_mb"), json.dumps(outputs), json.dumps(result.get("report")), name))

    def record_failed(self, name: str, error: str, result: dict | None, wall_s: float) -> None:
        result = result or {}
        self._write("UPDATE assets SET status = 'failed', error = ?, worker = COALESCE(?, worker), finished = ?, "
                    "wall_s = ?, seconds = ?, peak_rss_mb = ?, outputs = NULL, report = NULL WHERE name = ?",
                    (error, result.get("worker"), time.time(), wall_s, json.dumps(result.get("seconds", {})),
                     result.get("peak_rss_mb"), name))

    def rows(self, names: list[str] | None = None) -> list[dict]:
        """The asset rows (JSON columns decoded), in ``names`` order (default: all, by name)."""
        found = {r["name"]: _decoded(r) for r in self.db.execute("SELECT * FROM assets ORDER BY name")}
        return list(found.values()) if names is None else [found[n] for n in names if n in found]

    def running(self) -> list[dict]:
        return [_decoded(r) for r in self.db.execute("SELECT * FROM assets WHERE status = 'running'")]


def _decoded(row) -> dict:
    out = dict(row)
    for key in JSON_COLUMNS:
        if out.get(key) is not None:
            out[key] = json.loads(out[key])
    return out


def _files_present(root: Path, outputs) -> bool:
    if not outputs:
        return False
    files = json.loads(outputs) if isinstance(outputs, str) else outputs
    return all((Path(root) / rel).is_file() for rel in files.values())


def read_manifest(path: str | Path) -> list[dict]:
    """Every asset row of the manifest at ``path``, read-only (for tests, the bench and a look while it runs)."""
    db = sqlite3.connect(f"file:{Path(path)}?mode=ro", uri=True, timeout=30)
    db.row_factory = sqlite3.Row
    try:
        return [_decoded(r) for r in db.execute("SELECT * FROM assets ORDER BY name")]
    finally:
        db.close()


def host_pid(pid: int | None = None) -> str:
    """``host:pid`` of this process (or of ``pid`` on this host)."""
    return f"{socket.gethostname()}:{os.getpid() if pid is None else pid}"
