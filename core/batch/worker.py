"""One batch worker: the model, loaded once, and the task of one asset.

``AssetWorker.process(job)`` is the whole task: load the file, ``core.pipeline.run`` (predict, post-process,
unwrap), the report (``PipelineResult.report`` against the mesh's own labels), the export
(``core.pipeline.write_outputs``, into a private temporary folder) and the thumbnail. It returns the files' bytes
to the driver, which alone writes the output folder, so a worker killed mid-task leaves nothing there. An asset's
error comes back as one line naming the file; only a dead worker process (a crash, ``kill -9``, the memory
limit) or a timeout is seen by the driver as an exception.

Ray-free: ``core.batch.runner`` wraps the class in a Ray actor; tests and the bench can use it directly.
"""

from __future__ import annotations

import os
import signal
import socket
import tempfile
import threading
import time
import warnings
from pathlib import Path

from core.errors import GraphSeamError

MB = 1024 * 1024
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "IGL_NUM_THREADS")
DEFAULT_SETTINGS = {"format": "obj", "quality": "final", "threads": 1, "memory_limit_mb": None,
                    "thumbnail_size": 256}


def rss_bytes() -> int:
    """This process's resident memory now (0 where ``/proc`` is absent)."""
    try:
        with open("/proc/self/statm", "rb") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def peak_rss_bytes() -> int:
    """This process's peak resident memory since the last :func:`reset_peak_rss` (``VmHWM``)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def reset_peak_rss() -> None:
    """Start :func:`peak_rss_bytes` again from the current resident memory (Linux ``clear_refs``; a no-op
    elsewhere, where the peak is the process's lifetime peak)."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
    except OSError:
        pass


class MemoryWatchdog:
    """Samples this process's resident memory every ``interval`` seconds while a job runs; above ``limit_mb`` it
    calls ``on_limit(job, message)`` (the Ray actor stores the message where the driver finds it) and kills the
    process, since a running native stage cannot be interrupted any other way."""

    def __init__(self, limit_mb: float | None, on_limit=None, interval: float = 0.05):
        self.limit = None if not limit_mb else float(limit_mb) * MB
        self.on_limit = on_limit
        self.interval = interval
        self._job: dict | None = None
        self._peak = 0
        if self.limit is not None:
            threading.Thread(target=self._watch, name="graphseam-memory-watchdog", daemon=True).start()

    def begin(self, job: dict) -> None:
        reset_peak_rss()
        self._peak = rss_bytes()
        self._job = job

    def end(self) -> float:
        """Peak resident memory of the job, in MB."""
        self._job = None
        return max(self._peak, peak_rss_bytes()) / MB

    def _watch(self) -> None:
        while True:
            time.sleep(self.interval)
            job = self._job
            if job is None:
                continue
            rss = rss_bytes()
            self._peak = max(self._peak, rss)
            if rss > self.limit:
                message = (f"{job['input']}: exceeded the memory limit of {self.limit / MB:.0f} MB "
                           f"(worker resident memory {rss / MB:.0f} MB)")
                try:
                    if self.on_limit is not None:
                        self.on_limit(job, message)
                finally:
                    os.kill(os.getpid(), signal.SIGKILL)


def error_line(exc: BaseException, path: str) -> str:
    """One line for the manifest: GraphSeam's own message (which names the file), else the exception's type and
    message after the file's name."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, GraphSeamError):
        text = f"{type(exc).__name__}: {text}"
    if path not in text:
        text = f"{path}: {text}"
    return text[:1000]


class AssetWorker:
    """What one worker process holds: the model (``core.learn.infer.load_inference_model``) with its tuned
    post-processing settings (``core.seams.tuning.params_for``), the unwrap options and the memory watchdog.

    ``settings``: ``format`` (``obj``/``glb``), ``quality`` (``final``/``preview``), ``threads`` (torch and
    BLAS threads), ``memory_limit_mb`` (None: no limit), ``thumbnail_size`` (pixels)."""

    def __init__(self, model_dir: str | Path, settings: dict | None = None, on_limit=None):
        self.settings = {**DEFAULT_SETTINGS, **(settings or {})}
        threads = max(1, int(self.settings["threads"]))
        for var in THREAD_VARIABLES:  # for what reads them later: MKL behind PARDISO, libigl at its first loop
            os.environ[var] = str(threads)
        t = time.perf_counter()
        from core.learn import blas_threads
        from core.learn.infer import is_numpy_model, load_inference_model
        from core.seams.tuning import params_for
        from core.uv import sparse_solve
        from core.uv.unwrap import UnwrapOptions

        sparse_solve.limit_threads(threads)  # PARDISO otherwise factors on every core (sparse_solve.PARDISO_THREADS)
        # the numpy network for the shipped architectures: no torch in the worker, and no OpenMP pool of its own
        # (torch's scatter_add sorts on a second OpenMP thread whatever set_num_threads says)
        self.model = load_inference_model(model_dir)
        if not is_numpy_model(self.model):
            import torch

            torch.set_num_threads(threads)
        blas_threads.limit(threads)  # numpy's OpenBLAS was loaded with Ray, before the variables above
        self.params = params_for(self.model)
        self.options = UnwrapOptions(quality=self.settings["quality"])
        self.startup_s = time.perf_counter() - t
        self.watchdog = MemoryWatchdog(self.settings["memory_limit_mb"], on_limit)
        self.jobs = 0

    def info(self) -> dict:
        return {"worker": f"{socket.gethostname()}:{os.getpid()}", "pid": os.getpid(), "host": socket.gethostname(),
                "startup_s": self.startup_s, "rss_mb": rss_bytes() / MB}

    def process(self, job: dict) -> dict:
        """Run one asset. ``job``: ``name``, ``input`` (path), ``attempt``. Returns ``status`` (``done`` or
        ``failed``), ``error``, ``seconds`` (per stage, ``task`` and its CPU time ``cpu``), ``report``, ``files``
        (``map`` and ``thumbnail`` bytes), ``worker``, ``peak_rss_mb``."""
        t0, c0 = time.perf_counter(), time.process_time()
        seconds: dict[str, float] = {}
        out = {"name": job["name"], "worker": self.info()["worker"], "attempt": job.get("attempt", 1)}
        self.watchdog.begin(job)
        try:
            out.update(self._run(job, seconds), status="done", error=None)
        except Exception as exc:  # every asset error is data: the batch goes on
            out.update(status="failed", error=error_line(exc, str(job["input"])))
        finally:
            out["peak_rss_mb"] = round(self.watchdog.end(), 1)
        self.jobs += 1
        seconds["task"] = time.perf_counter() - t0
        seconds["cpu"] = time.process_time() - c0  # this process's CPU time on the task (all its threads)
        out["seconds"] = {k: round(v, 6) for k, v in seconds.items()}
        return out

    def _run(self, job: dict, seconds: dict) -> dict:
        from core import pipeline
        from core.batch.thumbnail import uv_thumbnail
        from core.io import load_mesh

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            t = time.perf_counter()
            mesh = load_mesh(job["input"])
            seconds["load"] = time.perf_counter() - t
            t = time.perf_counter()
            result = pipeline.run(mesh, model=self.model, params=self.params, options=self.options)
            whole = time.perf_counter() - t
            seconds["predict"] = result.seconds.get("predict", 0.0)
            seconds["postprocess"] = sum(v for k, v in result.seconds.items() if k != "predict")
            seconds["unwrap"] = max(whole - seconds["predict"] - seconds["postprocess"], 0.0)
            t = time.perf_counter()
            report = result.report(labels=pipeline.own_labels(mesh))
            report = {"input": str(job["input"]), "faces": int(mesh.n_faces), "vertices": int(mesh.n_vertices),
                      **report, "warnings": [str(w.message) for w in caught]}
            seconds["report"] = time.perf_counter() - t
        t = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="graphseam-batch-") as tmp:
            path = Path(tmp) / f"{job['name']}.{self.settings['format']}"
            pipeline.write_outputs(mesh, result.unwrap, path)
            data = path.read_bytes()
        seconds["export"] = time.perf_counter() - t
        t = time.perf_counter()
        thumbnail = uv_thumbnail(result.unwrap, int(self.settings["thumbnail_size"]))
        seconds["thumbnail"] = time.perf_counter() - t
        return {"report": report, "files": {"map": data, "thumbnail": thumbnail}}
