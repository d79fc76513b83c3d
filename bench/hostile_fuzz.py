"""The loader fuzz of ``bench.bench_hostile`` (and of the hostile tests' small sample): real files from
../shared/data, mutated, loaded by ``core.io.load_mesh`` in worker processes capped at 2 GiB of address space.

Seeds: small real OBJ files, the glTF files with external buffers and the GLB files of the Godot demo projects
(``godot_demo_projects/originals``, see its PROVENANCE.md), and PLY files converted from the OBJ seeds (binary and
ASCII, per-corner ``texcoord`` and per-vertex ``u v``), since ../shared/data holds no PLY. A case is one seed and
one random seed: 1 to 3 mutations, either on bytes (bit flips, interesting bytes, inserted tokens, deleted,
duplicated or spliced runs, truncation, replaced numbers, shuffled lines) or, for glTF and GLB, on the JSON
document (a value replaced by an interesting one, a key dropped, an array element repeated), re-packed so the
mutation reaches the reader. Each case's outcome is ``loaded``, ``error`` (one GraphSeamError line),
``fallback`` (the one line of ``load_mesh``'s safety net for an exception a reader did not anticipate),
``memory`` (an allocation refused by the 2 GiB cap), ``traceback`` (anything else escaping) or ``hang`` (more
than 10 s of CPU time, or no answer within the kill limit, 60 s of wall time, after which the worker is killed and
replaced). Hangs are judged on CPU time so that a busy shared machine does not turn a slow case into a hang; a
case blocked without using the CPU (a FIFO) still meets the wall-time kill.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing as mp
import random
import re
import resource
import shutil
import struct
import tempfile
import time
import traceback
import warnings
from multiprocessing.connection import wait
from pathlib import Path

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
GODOT = "godot_demo_projects"
OBJ_SEEDS = ("keenan_crane/spot_control_mesh.obj", "khronos_gltf2/StainedGlassLamp__bulbs.obj",
             "khronos_gltf2/Fox__fox1.obj", f"{GODOT}/truck_town_tree_trunk.obj", f"{GODOT}/LeftHandHumanoid.obj")
GLTF_SEEDS = ((f"{GODOT}/originals/LeftHandHumanoid.gltf", ("LeftHandHumanoid.bin",)),
              (f"{GODOT}/originals/truck_town_tree/scene.gltf", ("scene.bin",)),
              (f"{GODOT}/originals/plastic_monobloc_chair_01_1k.gltf", ("plastic_monobloc_chair_01.bin",)))
GLB_SEEDS = (f"{GODOT}/originals/squash_the_creeps_mob.glb", f"{GODOT}/originals/squash_the_creeps_player.glb")
MEMORY_LIMIT = 2 << 30
HANG_SECONDS = 10.0
OUTCOMES = ("loaded", "error", "fallback", "memory", "traceback", "hang")

INTERESTING_BYTES = b"\x00\xff\x7f\x80\x01-+.eE9/\\\n\r\t \"[]{},:#"
TOKENS = [b"nan", b"inf", b"-inf", b"-1", b"0", b"4294967295", b"2147483648", b"1e308", b"-1e308", b"1e-320",
          b"99999999999999999999", b"9" * 400, b"../", b"%2e%2e/", b"/dev/zero", b"\xef\xbb\xbf", b"\\\n", b"#",
          b"f 1 2 3\n", b"v 0 0 0\n", b"vt 0 0\n", b"g " + b"x" * 300 + b"\n", b"f 1/1/1 2//2 -999999\n",
          b"element vertex 4000000000\n", b"property list uchar int vertex_indices\n", b"end_header\n"]
JSON_VALUES = [-1, 0, 1, 2, 3, 5123, 5126, 2 ** 31, 2 ** 32 + 5, 10 ** 12, 10 ** 300, 1e308, -1e308, 0.5, float("nan"),
               True, False, None, "", "x", [], {}, [0, 0], [[]], "../../../../etc/passwd", "/dev/zero", "data:,",
               "data:application/octet-stream;base64,AAAA", "%2e%2e/%2e%2e/x.bin", "SCALAR", "VEC3", "MAT4"]
_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


# --- seeds -------------------------------------------------------------------------------------------------------

def _ply_with_vertex_uvs(mesh) -> bytes:
    """ASCII PLY with per-vertex ``u v`` (the exporter-split layout), from a mesh with corner UVs."""
    import numpy as np

    uv = np.zeros((mesh.n_vertices, 2))
    if mesh.corner_uvs is not None:
        uv[mesh.faces.ravel()] = mesh.corner_uvs.reshape(-1, 2)
    head = (f"ply\nformat ascii 1.0\nelement vertex {mesh.n_vertices}\nproperty float x\nproperty float y\n"
            f"property float z\nproperty float u\nproperty float v\nelement face {mesh.n_faces}\n"
            "property list uchar int vertex_indices\nend_header\n")
    rows = [" ".join(f"{x:.6g}" for x in (*p, *t)) for p, t in zip(mesh.vertices, uv)]
    rows += [f"3 {a} {b} {c}" for a, b, c in mesh.faces.tolist()]
    return (head + "\n".join(rows) + "\n").encode()


def prepare_seeds(folder: Path) -> list[dict]:
    """Copy the seeds into ``folder`` (converting the PLY ones) and list them: ``{"format", "path",
    "companions"}``. Raises FileNotFoundError when ../shared/data is absent."""
    import warnings as _w

    from core.io import load_mesh
    from core.io.ply import ply_bytes

    if not (DATA / GODOT).is_dir():
        raise FileNotFoundError(f"the fuzz seeds are real files under {DATA} (absent here)")
    folder = Path(folder)
    seeds = []
    for rel in OBJ_SEEDS:
        seeds.append({"format": "obj", "path": str(DATA / rel), "companions": []})
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        for rel in OBJ_SEEDS[:4]:
            mesh = load_mesh(DATA / rel)
            stem = Path(rel).stem
            for kind, data in (("bin", ply_bytes(mesh, mesh.corner_uvs, binary=True)),
                               ("ascii", ply_bytes(mesh, mesh.corner_uvs, binary=False)),
                               ("vuv", _ply_with_vertex_uvs(mesh))):
                (folder / f"{stem}_{kind}.ply").write_bytes(data)
                seeds.append({"format": "ply", "path": str(folder / f"{stem}_{kind}.ply"), "companions": []})
    for rel, companions in GLTF_SEEDS:
        seeds.append({"format": "gltf", "path": str(DATA / rel),
                      "companions": [str((DATA / rel).parent / c) for c in companions]})
    for rel in GLB_SEEDS:
        seeds.append({"format": "glb", "path": str(DATA / rel), "companions": []})
    return seeds


# --- mutations ---------------------------------------------------------------------------------------------------

def _byte_mutation(rng: random.Random, data: bytearray) -> bytearray:
    n = len(data)
    op = rng.randrange(9)
    pos = rng.randrange(n) if n else 0
    if op == 0 and n:
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(n)] ^= 1 << rng.randrange(8)
    elif op == 1 and n:
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(n)] = rng.choice(INTERESTING_BYTES)
    elif op == 2:
        data[pos:pos] = rng.choice(TOKENS)
    elif op == 3 and n:
        del data[pos:pos + rng.choice((1, 2, 4, 16, 64, max(1, n // 10)))]
    elif op == 4 and n:
        size = rng.choice((1, 8, 64, 512, max(1, n // 4)))
        data[rng.randrange(n):rng.randrange(n)] = data[pos:pos + size] * rng.choice((1, 2, 16))
    elif op == 5 and n:
        del data[pos:]
    elif op == 6:
        numbers = list(_NUMBER.finditer(data))
        if numbers:
            m = rng.choice(numbers)
            data[m.start():m.end()] = rng.choice(TOKENS[:13])
    elif op == 7:
        lines = bytes(data).split(b"\n")
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        if rng.random() < 0.5:
            lines.insert(i, lines[j])
        else:
            lines.pop(i)
        data = bytearray(b"\n".join(lines))
    elif n:
        other = rng.randrange(n)
        data[pos:pos + 32] = data[other:other + 32]
    return data


def _walk(value, path=()):
    yield path, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _walk(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value[:64]):
            yield from _walk(v, path + (i,))


def _json_mutation(rng: random.Random, doc: dict) -> dict:
    places = [p for p, _ in _walk(doc) if p]
    if not places:
        return doc
    path = rng.choice(places)
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    op = rng.randrange(4)
    if op == 0 or op == 3:
        parent[path[-1]] = rng.choice(JSON_VALUES)
    elif op == 1 and isinstance(parent, dict):
        del parent[path[-1]]
    elif isinstance(parent, list):
        parent.extend([parent[path[-1]]] * rng.choice((1, 2, 100)))
    return doc


def _glb_split(raw: bytes):
    if raw[:4] != b"glTF" or len(raw) < 20:
        return None
    n, kind = struct.unpack_from("<II", raw, 12)
    if kind != 0x4E4F534A:
        return None
    return json.loads(raw[20:20 + n]), raw[20 + n:]


def _glb_join(doc: dict, rest: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    return struct.pack("<4sIIII", b"glTF", 2, 20 + len(text) + len(rest), len(text), 0x4E4F534A) + text + rest


def mutate(raw: bytes, fmt: str, seed: int) -> bytes:
    """``raw`` after 1 to 3 mutations drawn from ``seed`` (structure-aware half of the time for glTF and GLB)."""
    rng = random.Random(seed)
    if fmt in ("gltf", "glb") and rng.random() < 0.5:
        parts = _glb_split(raw) if fmt == "glb" else (json.loads(raw), None)
        if parts is not None:
            doc, rest = parts
            for _ in range(rng.randint(1, 3)):
                doc = _json_mutation(rng, doc)
            return _glb_join(doc, rest) if fmt == "glb" else json.dumps(doc).encode()
    data = bytearray(raw)
    for _ in range(rng.randint(1, 3)):
        data = _byte_mutation(rng, data)
    return bytes(data)


# --- the workers -------------------------------------------------------------------------------------------------

def _classify(path: Path) -> tuple[str, str]:
    from core.errors import GraphSeamError
    from core.io import load_mesh

    try:
        load_mesh(path)
        return "loaded", ""
    except GraphSeamError as exc:
        message = str(exc)
        if "MemoryError" in message:
            return "memory", message[:300]
        if "\n" in message or len(message) > 1000:
            return "traceback", f"a message of {len(message)} characters over several lines: {message[:300]!r}"
        return ("fallback" if "cannot be read as" in message else "error"), message[:300]
    except MemoryError:
        return "memory", "MemoryError"
    except Exception as exc:  # what the fuzz looks for: report it, never hide it
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        return "traceback", f"{type(exc).__name__}: {str(exc)[:200]} at {Path(frame.filename).name}:{frame.lineno}"


def _worker(conn, seeds: list[dict], folder: str) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    importlib.import_module("core.io")  # loaded before the first case is timed

    folder = Path(folder)
    raw = [Path(s["path"]).read_bytes() for s in seeds]
    for s in seeds:
        for companion in s["companions"]:
            shutil.copy(companion, folder / Path(companion).name)
    try:
        while True:
            job = conn.recv()
            if job is None:
                break
            case, index, seed = job
            fmt = seeds[index]["format"]
            path = folder / f"case{case % 7}.{fmt}"
            path.write_bytes(mutate(raw[index], fmt, seed))
            t, cpu = time.perf_counter(), time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                outcome, detail = _classify(path)
            conn.send((case, outcome, detail, time.perf_counter() - t, time.process_time() - cpu,
                       resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _start(ctx, seeds, folder: Path):
    """A worker writing its cases in a fresh folder under ``folder`` (removed by the caller, even if killed)."""
    parent, child = ctx.Pipe()
    work = tempfile.mkdtemp(prefix="worker-", dir=folder)
    proc = ctx.Process(target=_worker, args=(child, seeds, work), daemon=True)
    proc.start()
    child.close()
    return proc, parent


def run_fuzz(cases: int, workers: int = 2, seed: int = 0, seeds: list[dict] | None = None,
             hang_seconds: float = HANG_SECONDS, kill_seconds: float = 60.0) -> dict:
    """Run ``cases`` mutated loads over ``workers`` processes. Returns per-format counts of every outcome, the
    slowest case, the workers' peak memory and up to 20 findings (every outcome but loaded / error)."""
    folder = Path(tempfile.mkdtemp(prefix="graphseam-seeds-"))
    try:
        seeds = seeds or prepare_seeds(folder)
        rng = random.Random(seed)
        by_format: dict[str, list[int]] = {}
        for i, s in enumerate(seeds):
            by_format.setdefault(s["format"], []).append(i)
        formats = sorted(by_format)
        # Formats in turn (each gets a quarter of the cases), a random seed file of that format, a random mutation.
        jobs = [(i, rng.choice(by_format[formats[i % len(formats)]]), rng.randrange(2 ** 31)) for i in range(cases)]
        return _drive(jobs, seeds, workers, hang_seconds, kill_seconds, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _drive(jobs, seeds, workers, hang_seconds, kill_seconds, folder: Path) -> dict:
    ctx = mp.get_context("spawn")  # never fork a parent that may hold torch's or BLAS's threads
    pool = [_start(ctx, seeds, folder) for _ in range(max(1, workers))]
    busy: dict[int, tuple] = {}  # worker -> (job, started)
    todo = list(reversed(jobs))
    counts = {fmt: dict.fromkeys(("cases",) + OUTCOMES, 0) for fmt in ("obj", "ply", "gltf", "glb")}
    summary = {"counts": counts, "slowest_s": 0.0, "slowest_cpu_s": 0.0, "slowest_case": None, "peak_rss_mb": 0.0,
               "findings": [], "over_hang_limit": 0}

    def record(job, outcome, detail, seconds, cpu):
        fmt = seeds[job[1]]["format"]
        if outcome != "hang" and cpu > hang_seconds:
            summary["over_hang_limit"] += 1
            outcome, detail = "hang", f"finished, but after {cpu:.1f} s of CPU: {detail}"
        counts[fmt]["cases"] += 1
        counts[fmt][outcome] += 1
        summary["slowest_cpu_s"] = max(summary["slowest_cpu_s"], cpu)
        if seconds > summary["slowest_s"]:
            summary["slowest_s"], summary["slowest_case"] = seconds, {"seed": seeds[job[1]]["path"], "mutation": job[2]}
        if outcome not in ("loaded", "error") and len(summary["findings"]) < 20:
            summary["findings"].append({"format": fmt, "seed": Path(seeds[job[1]]["path"]).name, "mutation": job[2],
                                        "outcome": outcome, "detail": detail})

    while todo or busy:
        for w, (proc, conn) in enumerate(pool):
            if w not in busy and todo:
                job = todo.pop()
                conn.send(job)
                busy[w] = (job, time.perf_counter())
        ready = wait([pool[w][1] for w in busy], timeout=1.0)
        for w in list(busy):
            proc, conn = pool[w]
            job, started = busy[w]
            if conn in ready:
                try:
                    _, outcome, detail, seconds, cpu, rss = conn.recv()
                except EOFError:  # the worker died (a crash below Python): a finding, and a fresh worker
                    outcome, detail, seconds, cpu, rss = "traceback", f"worker died (exit {proc.exitcode})", 0, 0, 0
                    proc.join(5)
                    pool[w] = _start(ctx, seeds, folder)
                summary["peak_rss_mb"] = max(summary["peak_rss_mb"], rss)
                record(job, outcome, detail, seconds, cpu)
                del busy[w]
            elif time.perf_counter() - started > kill_seconds:
                proc.kill()
                proc.join(5)
                pool[w] = _start(ctx, seeds, folder)
                record(job, "hang", f"no answer after {kill_seconds:.0f} s", kill_seconds, kill_seconds)
                del busy[w]
    for proc, conn in pool:
        conn.send(None)
        proc.join(10)
    return summary
