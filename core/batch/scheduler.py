"""The scheduling of a batch on Ray: a pool of actors (``core.batch.worker.AssetWorker``, one model each), one task
in flight per actor, and what happens to every result.

A result that is ``done`` has its files written (atomically, by the driver alone) and its manifest row; a failed
one, or a task whose worker died (a crash, ``kill -9``, the memory watchdog) or ran past the timeout (the driver
then kills the actor), is retried ``retries`` times, on a fresh actor when the old one is gone, then recorded as
failed with its message. The memory watchdog leaves its message in Ray's internal key-value store under the job's
key, where the driver reads it when it sees the actor die.
"""

from __future__ import annotations

import json
import time
import uuid
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from core.batch.assets import FORMATS, Layout, write_file
from core.batch.manifest import Asset, Manifest
from core.errors import GraphSeamError
from core.progress import ProgressCallback, report
from core.versioned import json_ready

KV_PREFIX = "graphseam-batch"
STARTUP_LIMIT_S = 300.0
"""A batch whose workers have not started after this long (no CPUs free on the cluster?) stops with an error."""


def _actor_class(ray):
    """The Ray actor around :class:`core.batch.worker.AssetWorker` (made here, so that Ray is imported lazily)."""
    from core.batch.worker import AssetWorker

    class BatchWorker:
        def __init__(self, model_dir: str, settings: dict, kv_prefix: str):
            def on_limit(job, message):
                from ray.experimental import internal_kv

                internal_kv._internal_kv_put(f"{kv_prefix}:{job['name']}:{job['attempt']}", message, overwrite=True)

            self.worker = AssetWorker(model_dir, settings, on_limit)

        def info(self) -> dict:
            return self.worker.info()

        def process(self, job: dict) -> dict:
            return self.worker.process(job)

    return ray.remote(max_restarts=0, max_task_retries=0)(BatchWorker)


@dataclass
class _Slot:
    """One actor of the pool: the handle, its ``info()`` once started, the job it runs."""

    actor: object
    starting: object = None
    info: dict | None = None
    job: dict | None = None
    ref: object = None
    dispatched: float = 0.0


class Scheduler:
    """Keeps one task in flight per actor until every asset is done or failed."""

    def __init__(self, ray, manifest: Manifest, layout: Layout, options, run_id: int, workers: int,
                 progress: ProgressCallback | None = None):
        self.ray, self.manifest, self.layout, self.options = ray, manifest, layout, options
        self.run_id, self.progress = run_id, progress
        self.kv_prefix = f"{KV_PREFIX}:{uuid.uuid4().hex}"
        self.actor_cls = _actor_class(ray).options(num_cpus=options.threads)
        self.slots = [self._new_slot() for _ in range(workers)]
        self.worker_infos: list[dict] = []
        self.start_failures = 0

    def _new_slot(self) -> _Slot:
        actor = self.actor_cls.remote(str(Path(self.options.model).resolve()), self.options.worker_settings(),
                                      self.kv_prefix)
        return _Slot(actor=actor, starting=actor.info.remote())

    def _replace(self, slot: _Slot, kill: bool, fresh: bool = True) -> None:
        """Stop the slot's actor (``kill``) and start a fresh one, or with ``fresh=False`` leave the slot empty
        until there is work for it again (``actor`` None)."""
        if kill and slot.actor is not None:
            self.ray.kill(slot.actor, no_restart=True)
        new = self._new_slot() if fresh else _Slot(actor=None)
        slot.actor, slot.starting, slot.info, slot.job, slot.ref = new.actor, new.starting, None, None, None

    def run(self, todo: list[Asset], counts: dict) -> None:
        queue = deque((asset, 1) for asset in todo)
        total, finished = len(todo), 0
        report(self.progress, "batch", 0, total)
        started = time.perf_counter()
        while queue or any(s.job is not None for s in self.slots):
            if not self.worker_infos and time.perf_counter() - started > STARTUP_LIMIT_S:
                raise GraphSeamError(f"no batch worker started within {STARTUP_LIMIT_S:g} s (are CPUs free on the "
                                     f"Ray cluster?)")
            for slot in self.slots:
                if slot.actor is None and queue:
                    self._replace(slot, kill=False)
                if slot.info is not None and slot.job is None and queue:
                    self._dispatch(slot, *queue.popleft())
            waiting = [s.ref for s in self.slots if s.ref is not None] + \
                      [s.starting for s in self.slots if s.starting is not None]
            ready, _ = self.ray.wait(waiting, num_returns=1, timeout=0.2)
            for slot in self.slots:
                if slot.starting is not None and slot.starting in ready:
                    self._started(slot)
                elif slot.ref is not None and slot.ref in ready:
                    finished += self._finished(slot, queue, counts)
                elif slot.job is not None and self._timed_out(slot):
                    finished += self._give_up_on(slot, queue, counts, self._timeout_message(slot.job))
                    counts["timed_out"] += 1
            report(self.progress, "batch", finished, total, failed=counts["failed"])

    def _started(self, slot: _Slot) -> None:
        try:
            slot.info = self.ray.get(slot.starting)
            self.worker_infos.append(slot.info)
            self.start_failures = 0
        except self.ray.exceptions.RayError as exc:
            self.start_failures += 1
            if self.start_failures > 2 * len(self.slots):
                raise GraphSeamError(f"the batch workers cannot start: {_first_line(exc)}") from None
            self._replace(slot, kill=False)
            return
        slot.starting = None

    def _dispatch(self, slot: _Slot, asset: Asset, attempt: int) -> None:
        slot.job = {"name": asset.name, "input": asset.input, "attempt": attempt, "asset": asset}
        job = {k: v for k, v in slot.job.items() if k != "asset"}
        self.manifest.mark_running(asset.name, attempt, slot.info["worker"], self.run_id)
        slot.dispatched = time.perf_counter()
        slot.ref = slot.actor.process.remote(job)

    def _timed_out(self, slot: _Slot) -> bool:
        limit = self.options.timeout_s
        return limit is not None and time.perf_counter() - slot.dispatched > limit

    def _ran_too_long(self, result: dict) -> bool:
        """Whether a task that did return ran past the timeout by its worker's own clock."""
        limit = self.options.timeout_s
        return limit is not None and result.get("seconds", {}).get("task", 0.0) > limit

    def _timeout_message(self, job: dict) -> str:
        return f"{job['input']}: timed out after {self.options.timeout_s:g} s"

    def _finished(self, slot: _Slot, queue: deque, counts: dict) -> int:
        try:
            result = self.ray.get(slot.ref)
        except self.ray.exceptions.RayError as exc:
            counts["workers_lost"] += 1
            return self._give_up_on(slot, queue, counts, self._death_message(slot, exc))
        job, wall = slot.job, time.perf_counter() - slot.dispatched
        slot.job, slot.ref = None, None
        if self._ran_too_long(result):  # it finished before the driver looked: still past the limit
            counts["timed_out"] += 1
            return self._retry_or_fail(job, self._timeout_message(job), None, wall, queue, counts)
        if result["status"] == "done":
            outputs = self._write_files(job["name"], result)
            self.manifest.record_done(job["name"], result, outputs, time.perf_counter() - slot.dispatched)
            counts["done"] += 1
            return 1
        return self._retry_or_fail(job, result["error"], result, wall, queue, counts)

    def _give_up_on(self, slot: _Slot, queue: deque, counts: dict, message: str) -> int:
        """The slot's task is lost (its worker died, or it timed out): start a fresh actor and retry the job."""
        job, wall = slot.job, time.perf_counter() - slot.dispatched
        finished = self._retry_or_fail(job, message, None, wall, queue, counts)
        self._replace(slot, kill=True, fresh=bool(queue))  # no fresh actor when nothing is left for it
        return finished

    def _retry_or_fail(self, job: dict, message: str, result: dict | None, wall: float, queue: deque,
                       counts: dict) -> int:
        if job["attempt"] <= self.options.retries:
            counts["retried"] += 1
            queue.append((job["asset"], job["attempt"] + 1))
            return 0
        self._remove_files(job["name"])
        self.manifest.record_failed(job["name"], message, result, wall)
        counts["failed"] += 1
        return 1

    def _death_message(self, slot: _Slot, exc) -> str:
        from ray.experimental import internal_kv

        key = f"{self.kv_prefix}:{slot.job['name']}:{slot.job['attempt']}"
        try:
            found = internal_kv._internal_kv_get(key)
            if found is not None:
                internal_kv._internal_kv_del(key)
                return found.decode("utf-8", "replace")
        except Exception:  # the KV store is a convenience; the generic message still names the file
            pass
        return f"{slot.job['input']}: the worker process died while working on it ({_first_line(exc)})"

    def _write_files(self, name: str, result: dict) -> dict:
        outputs = self.layout.outputs(name)
        root = self.layout.root
        write_file(root / outputs["map"], result["files"]["map"])
        write_file(root / outputs["report"], json.dumps(json_ready(result["report"]), indent=2) + "\n")
        write_file(root / outputs["thumbnail"], result["files"]["thumbnail"])
        for fmt in FORMATS:  # a map of the asset in another format, from an earlier run, is stale now
            if f"maps/{name}.{fmt}" != outputs["map"]:
                (root / "maps" / f"{name}.{fmt}").unlink(missing_ok=True)
        return outputs

    def _remove_files(self, name: str) -> None:
        """A failed asset keeps no outputs from an earlier version of its input."""
        for rel in [*self.layout.outputs(name).values(), *(f"maps/{name}.{fmt}" for fmt in FORMATS)]:
            (self.layout.root / rel).unlink(missing_ok=True)


def _first_line(exc) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return (lines[0] if lines else type(exc).__name__)[:300]
