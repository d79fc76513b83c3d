"""The batch driver: Ray, a pool of actors (one model each), one task per asset, and the manifest.

``run_batch(inputs, BatchOptions(...))`` plans the batch with the manifest (what is done for the same input and
settings is skipped), starts Ray in-process (``num_cpus`` = the workers, a small object store, no dashboard) or
connects to a cluster (``address``), keeps one task in flight per actor, and for every result writes the asset's
files (atomically) and its manifest row. A task that fails, times out or kills its worker is retried
(``retries`` times, on a fresh actor when the old one died or was stopped), then recorded as failed with its
message; the batch goes on. At the end it writes the summary (``core.batch.summary``).

Ray is imported here only inside functions: it is the optional ``batch`` extra.
"""

from __future__ import annotations

import logging
import os
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from core.batch.assets import FORMATS, Layout, collect_inputs, input_hash, settings_hash
from core.batch.manifest import Manifest
from core.batch.scheduler import Scheduler
from core.errors import GraphSeamError, ModelError
from core.progress import ProgressCallback

TIMED_STAGES = ("load", "predict", "postprocess", "unwrap", "export")
"""The stages an asset's overhead is measured beyond (``wall_s`` minus their sum)."""


@dataclass(frozen=True)
class BatchOptions:
    """How to run a batch.

    Attributes:
        model: model folder (``core.learn.checkpoint``).
        out: the output folder (``core.batch.assets`` layout).
        workers: actors (default: the local cores, or the cluster's CPUs with ``address``).
        address: an existing Ray cluster (``HOST:PORT``); None starts Ray in this process.
        format: ``obj`` or ``glb``.  quality: ``final`` or ``preview`` (``core.uv.unwrap.UnwrapOptions``).
        timeout_s: per-asset limit (None: none).  memory_limit_mb: per-worker resident memory limit (None: none).
        retries: extra attempts of an asset that failed, timed out or killed its worker.
        retry_failed: redo assets the manifest records as failed for the same input and settings.
        threads: torch/BLAS threads per worker (= the CPUs each actor reserves).
        object_store_mb: the in-process Ray's object store.
    """

    model: Path
    out: Path
    workers: int | None = None
    address: str | None = None
    format: str = "obj"
    quality: str = "final"
    timeout_s: float | None = 600.0
    memory_limit_mb: float | None = 4096.0
    retries: int = 1
    retry_failed: bool = False
    threads: int = 1
    thumbnail_size: int = 256
    object_store_mb: int = 200

    def worker_settings(self) -> dict:
        return {"format": self.format, "quality": self.quality, "threads": self.threads,
                "memory_limit_mb": self.memory_limit_mb, "thumbnail_size": self.thumbnail_size}

    def output_settings(self) -> dict:
        """What changes an asset's outputs (hashed into the manifest's ``settings_hash``)."""
        import core
        from core.batch.manifest import SCHEMA_VERSION

        return {"format": self.format, "quality": self.quality, "thumbnail_size": self.thumbnail_size,
                "graphseam": core.__version__, "manifest": SCHEMA_VERSION}


@dataclass
class BatchResult:
    """What a batch did: ``counts`` (``done``, ``failed``, ``skipped_done``, ``skipped_failed``, ``retried``,
    ``workers_lost``), the manifest rows of its assets, the workers' info and the wall time."""

    out: Path
    counts: dict
    rows: list
    workers: list = field(default_factory=list)
    seconds: float = 0.0
    ray: dict = field(default_factory=dict)


def check_options(options: BatchOptions) -> None:
    """Refuse bad settings before anything starts (one :class:`GraphSeamError` naming the problem)."""
    model = Path(options.model)
    for name in ("model.json", "weights.pt"):
        if not (model / name).is_file():
            raise ModelError(f"{model}: missing {name} (not a GraphSeam model folder?)" if model.is_dir()
                             else f"{model}: model folder not found")
    if options.format not in FORMATS:
        raise GraphSeamError(f"--format must be one of {', '.join(FORMATS)}, got {options.format!r}")
    if options.workers is not None and options.workers < 1:
        raise GraphSeamError(f"--workers must be at least 1, got {options.workers}")
    if options.timeout_s is not None and options.timeout_s <= 0:
        raise GraphSeamError(f"--timeout must be positive, got {options.timeout_s}")
    if options.memory_limit_mb is not None and options.memory_limit_mb <= 0:
        raise GraphSeamError(f"--memory-limit must be positive, got {options.memory_limit_mb}")
    if options.retries < 0:
        raise GraphSeamError(f"--retries must be >= 0, got {options.retries}")


def _hash_or_mark(path: Path) -> str:
    try:
        return input_hash(path)
    except OSError:  # unreadable: the worker's load reports why; never counts as done
        return f"unreadable-{uuid.uuid4().hex}"


def run_batch(inputs, options: BatchOptions, progress: ProgressCallback | None = None,
              command: str = "") -> BatchResult:
    """Run the batch of the mesh files in ``inputs`` (files and folders). Raises :class:`GraphSeamError` for bad
    options or inputs before Ray starts; an asset's own failure is recorded, never raised."""
    from core.batch.summary import write_summary

    t0 = time.perf_counter()
    check_options(options)
    files = collect_inputs(inputs)
    layout = Layout(Path(options.out), options.format)
    if layout.root.exists() and not layout.root.is_dir():
        raise GraphSeamError(f"{layout.root}: exists and is not a folder")
    settings = settings_hash(options.model, options.output_settings())
    with Manifest(layout.manifest) as manifest:  # the lock first: then no other batch writes here
        layout.prepare()
        plan = manifest.plan([(f, _hash_or_mark(f)) for f in files], settings, layout.root, options.retry_failed)
        counts = {"assets": len(plan.names), "todo": len(plan.todo), "done": 0, "failed": 0,
                  "skipped_done": len(plan.done), "skipped_failed": len(plan.failed), "retried": 0,
                  "workers_lost": 0, "timed_out": 0}
        workers, ray_info = [], {}
        run_id = manifest.start_run(command, options.address or "in-process", options.workers or 0, settings)
        if plan.todo:
            with ray_session(options, len(plan.todo)) as (ray, n_workers, ray_info):
                scheduler = Scheduler(ray, manifest, layout, options, run_id, n_workers, progress)
                scheduler.run(plan.todo, counts)
                workers = scheduler.worker_infos
        manifest.finish_run(run_id, counts)
        rows = manifest.rows(plan.names)
    result = BatchResult(out=layout.root, counts=counts, rows=rows, workers=workers,
                         seconds=time.perf_counter() - t0, ray=ray_info)
    write_summary(layout, result, options)
    return result


def check_address(address: str, timeout: float = 10.0) -> None:
    """Refuse a ``HOST:PORT`` where nothing listens, at once (Ray itself retries for minutes). Other forms
    (``auto``, ``ray://...``) are left to Ray."""
    import socket

    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or "/" in address:
        return
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout).close()
    except OSError as exc:
        raise GraphSeamError(f"--address {address}: no Ray cluster there ({exc.strerror or exc})") from None


@contextmanager
def ray_session(options: BatchOptions, todo: int):
    """``(ray, workers, info)``: Ray started in this process (stopped at the end) or connected to
    ``options.address``; an already initialised Ray (a caller's) is used as it is and left running."""
    try:
        import ray
    except ImportError:
        raise GraphSeamError("graphseam batch needs Ray: pip install -e \".[batch]\" "
                             "(or pip install \"ray[default]>=2.9\")") from None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    owned = not ray.is_initialized()
    t = time.perf_counter()
    if owned:
        common = {"log_to_driver": False, "logging_level": logging.ERROR, "namespace": "graphseam-batch"}
        if options.address:
            check_address(options.address)
            try:
                ray.init(address=options.address, **common)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise GraphSeamError(f"--address {options.address}: no Ray cluster to connect to "
                                     f"({' '.join(str(exc).split())[:300]})") from None
        else:
            cpus = (options.workers or os.cpu_count() or 1) * options.threads
            ray.init(num_cpus=cpus, object_store_memory=int(options.object_store_mb) * 1024 * 1024,
                     include_dashboard=False, address="local",
                     **common)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        workers = options.workers or max(1, cpus // options.threads)
        workers = max(1, min(workers, todo))
        info = {"address": options.address or "in-process", "cluster_cpus": cpus, "workers": workers,
                "init_s": round(time.perf_counter() - t, 3), "version": ray.__version__}
        yield ray, workers, info
    finally:
        if owned:
            ray.shutdown()


def overhead_s(row: dict) -> float | None:
    """An asset's time beyond its timed stages (``TIMED_STAGES``): dispatch, transfer, report, thumbnail and
    writing its files and row; None for an asset without timings."""
    seconds = row.get("seconds") or {}
    if row.get("wall_s") is None or not all(k in seconds for k in TIMED_STAGES):
        return None
    return float(row["wall_s"]) - sum(float(seconds[k]) for k in TIMED_STAGES)


def counts_line(result: BatchResult) -> str:
    c = result.counts
    skipped = c["skipped_done"] + c["skipped_failed"]
    return (f"{c['assets']} assets: {c['done']} done, {c['failed']} failed, {skipped} skipped "
            f"(done or failed before, unchanged), {c['retried']} retried, {c['workers_lost']} workers lost; "
            f"{result.seconds:.1f} s")


__all__ = ["BatchOptions", "BatchResult", "TIMED_STAGES", "check_options", "counts_line",
           "overhead_s", "ray_session", "run_batch"]
