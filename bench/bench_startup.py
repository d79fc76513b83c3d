"""Wall time of whole ``graphseam`` commands, from process start to exit (issue "A CLI that starts in a second").

Each command runs ``--runs`` times (default 5) in a fresh process after one untimed warm-up (file cache); the table
gives the median wall seconds and the median CPU seconds of the process (user + system: on shared cores the fairer
speed figure), and which of torch / torch_geometric the command imported. Targets: ``unwrap MESH --model M`` on a
5k-face mesh <= 2.5 s wall and ``info`` on the 37k-triangle MakeHuman base <= 1 s, on 2 cores.

Rows "torch backend" run the same command with the model loaded by torch (``core.learn.checkpoint``; what every
command did before the numpy backend); rows "numpy backend" with ``core.learn.infer.load_numpy_model`` also where
the command's own module still loads by torch. Both go through ``python -m bench.bench_startup --as BACKEND --
ARGS``, which patches the loader and runs ``main.cli(ARGS)``.

Then where the time goes: ``python -X importtime`` grouped by top-level package, and cProfile of the command's
run (after its imports), for ``info`` and for ``unwrap --model``; and warm/cold inference of the shipped models on
a 10k-face mesh by both backends with their largest probability difference (bench/bench_inference.py's mesh).

    python -m bench.bench_startup [--runs 5]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import BENCH_DATA, MAKEHUMAN, ROOT, machine_note, md_table, write_table

MODEL = ROOT / "resources" / "models" / "default"
BIG_MODEL = ROOT / "bench" / "models" / "x48_tuned-deep"
BASE = MAKEHUMAN / "base" / "base.obj"
MESH_3K = MAKEHUMAN / "proxymeshes" / "female1605.obj"
MESH_5K = BENCH_DATA / "startup" / "body_5k.obj"
"""The MakeHuman base body decimated to 5000 faces by ``graphseam decimate`` (seams and UVs kept), made once."""
HEAVY = ("torch", "torch_geometric")


# --- the child: one command with a chosen model loader -------------------------------------------------------------

def patch_loader(backend: str) -> None:
    """Make the commands load models by ``backend``: ``numpy`` (``core.learn.infer.load_numpy_model``, also for
    modules that import ``core.learn.checkpoint.load_model``), ``torch`` (``core.learn.checkpoint``) or ``as-is``."""
    import core.learn.infer as infer

    if backend == "torch":
        load = infer.load_inference_model
        infer.load_inference_model = lambda model_dir, backend="auto": load(model_dir, "torch")
    elif backend == "numpy":
        def load_numpy(model_dir):
            model = infer.load_numpy_model(model_dir)
            if model is None:
                raise SystemExit(f"{model_dir}: no numpy network for this model")
            return model

        import core.learn.checkpoint as checkpoint

        checkpoint.load_model = load_numpy  # what core/cli/unwrap.py loads with (infer keeps the original)
        infer.load_inference_model = lambda model_dir, backend="auto": load_numpy(model_dir)


def run_as(backend: str, argv: list[str], modules_out: str | None) -> int:
    """``main.cli(argv)`` with models loaded by ``backend`` (:func:`patch_loader`); with ``modules_out``, write
    which of :data:`HEAVY` were imported there."""
    patch_loader(backend)
    from main import cli

    try:
        return cli(argv)
    finally:
        if modules_out:
            Path(modules_out).write_text(json.dumps([m for m in HEAVY if m in sys.modules]))


# --- timing whole processes ----------------------------------------------------------------------------------------

def timed_process(cmd: list[str], env: dict | None = None) -> tuple[float, float]:
    """``(wall s, CPU s)`` of one run of ``cmd`` (CPU: user + system of the process and its children)."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{err[-2000:]}")
    return wall, usage.ru_utime + usage.ru_stime


def median_process(cmd: list[str], runs: int) -> dict:
    timed_process(cmd)  # warm-up: file cache, .pyc
    samples = [timed_process(cmd) for _ in range(runs)]
    return {"wall": statistics.median(s[0] for s in samples), "cpu": statistics.median(s[1] for s in samples),
            "walls": [round(s[0], 3) for s in samples]}


def heavy_imports(backend: str, args: list[str]) -> list[str]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "modules.json"
        subprocess.run([sys.executable, "-m", "bench.bench_startup", "--as", backend, "--modules", str(out), "--",
                        *args], cwd=ROOT, check=True, capture_output=True)
        return json.loads(out.read_text())


def command(backend: str, args: list[str]) -> list[str]:
    if backend == "as-is":
        beside = Path(sys.executable).with_name("graphseam")  # the console script itself, not a pyenv shim
        script = str(beside) if beside.is_file() else shutil.which("graphseam")
        return [script, *args] if script else [sys.executable, "-c", "import sys; from main import cli; "
                                                                      "sys.exit(cli())", *args]
    return [sys.executable, "-m", "bench.bench_startup", "--as", backend, "--", *args]


def ensure_5k_mesh() -> Path:
    if not MESH_5K.is_file():
        MESH_5K.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["graphseam", "--quiet", "decimate", str(BASE), "--group", "body", "--faces", "5000",
                        "--seed", "0", "--out", str(MESH_5K)], cwd=ROOT, check=True)
    return MESH_5K


def cases(tmp: Path) -> list[tuple[str, str, list[str]]]:
    """``(what, backend, graphseam arguments)`` of every timed command."""
    rel = lambda p: os.path.relpath(p, ROOT)  # noqa: E731
    m5, m3, model, base = rel(MESH_5K), rel(MESH_3K), rel(MODEL), rel(BASE)
    out = lambda name: str(tmp / name)  # noqa: E731
    return [
        ("info, 37k-triangle MakeHuman base", "as-is", ["info", base]),
        ("unwrap --from-uv, 5k faces", "as-is", ["unwrap", m5, "--from-uv", "--out", out("uv.obj")]),
        ("predict, 3k triangles (female1605)", "as-is", ["predict", m3, "--model", model, "--out", out("p3.npz")]),
        ("predict, 3k triangles (female1605)", "torch", ["predict", m3, "--model", model, "--out", out("p3.npz")]),
        ("predict, 5k faces", "as-is", ["predict", m5, "--model", model, "--out", out("p5.npz")]),
        ("predict, 5k faces", "torch", ["predict", m5, "--model", model, "--out", out("p5.npz")]),
        ("unwrap --model, 5k faces", "as-is", ["unwrap", m5, "--model", model, "--out", out("m.obj")]),
        ("unwrap --model, 5k faces", "numpy", ["unwrap", m5, "--model", model, "--out", out("m.obj")]),
        ("unwrap --model, 5k faces", "torch", ["unwrap", m5, "--model", model, "--out", out("m.obj")]),
    ]


IMPORT_FLOORS = [("python -c pass", "pass"), ("import numpy", "import numpy"),
                 ("import scipy.sparse.csgraph, scipy.spatial", "import scipy.sparse.csgraph, scipy.spatial"),
                 ("import core.io", "import core.io"),
                 ("build the graphseam parser", "from core.cli import build_parser; build_parser()"),
                 ("import torch", "import torch"), ("import torch_geometric", "import torch_geometric")]
"""What a start costs before any work: the interpreter, the array stack, GraphSeam's parser, torch."""


def command_table(tmp: Path, runs: int) -> tuple[str, list]:
    rows, data, torch_as_is = [], [], set()
    for what, backend, args in cases(tmp):
        cmd = command(backend, args)
        imported = heavy_imports(backend, args)
        if backend == "as-is" and "torch" in imported:
            torch_as_is.add(what)  # the command itself still loads by torch: its row is the torch backend's
        if backend == "torch" and what in torch_as_is:
            continue
        fig = median_process(cmd, runs)
        data.append({"what": what, "backend": backend, "command": cmd, **fig, "imports": imported})
        shown = " ".join(["graphseam" if backend == "as-is" else f"python -m bench.bench_startup --as {backend} --",
                          *[a if not a.startswith(str(tmp)) else Path(a).name for a in args]])
        rows.append([what, {"as-is": "as shipped", "numpy": "numpy backend", "torch": "torch backend"}[backend],
                     f"`{shown}`", f"{fig['wall']:.2f}", f"{fig['cpu']:.2f}", ", ".join(imported) or "neither"])
        print(" | ".join(rows[-1]), flush=True)
    for what, code in IMPORT_FLOORS:
        fig = median_process([sys.executable, "-c", code], runs)
        data.append({"what": what, "command": [sys.executable, "-c", code], **fig})
        rows.append([what, "", f"`python -c \"{code}\"`", f"{fig['wall']:.2f}", f"{fig['cpu']:.2f}", ""])
        print(" | ".join(rows[-1]), flush=True)
    header = ["command", "loader", "command line", "wall s (median)", "CPU s (median)", "imports torch / PyG"]
    return md_table(header, rows), data


# --- where the time goes -------------------------------------------------------------------------------------------

def import_breakdown(args: list[str], backend: str = "as-is") -> str:
    """``-X importtime`` of one command: self time summed per top-level package, the ten largest."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "bench.bench_startup", "--as", backend, "--",
                           *args], cwd=ROOT, capture_output=True, text=True, check=True)
    per_package: dict[str, int] = {}
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|\s*(\S+)", line)
        if m:
            root = m[3].split(".")[0]
            per_package[root] = per_package.get(root, 0) + int(m[1])
    total = sum(per_package.values())
    top = sorted(per_package.items(), key=lambda kv: -kv[1])[:10]
    rows = [[f"`{name}`", f"{us / 1000:.0f}", f"{100 * us / total:.0f}"] for name, us in top]
    return f"All imports: {total / 1000:.0f} ms.\n\n" + md_table(["package", "self ms", "%"], rows)


PROFILE = """
import contextlib, cProfile, io, pstats, sys, time
sys.argv = ["graphseam"]
from bench.bench_startup import patch_loader
patch_loader({backend!r})
from core.cli import build_parser, run
parser, _ = build_parser()
profile = cProfile.Profile()
t = time.perf_counter()
with contextlib.redirect_stdout(io.StringIO()):
    profile.runcall(run, parser, {args!r})
print(f"run (after imports), profiled: {{time.perf_counter() - t:.3f}} s wall")
out = io.StringIO()
pstats.Stats(profile, stream=out).sort_stats("cumulative").print_stats(16)
print("   ncalls" + out.getvalue().split("ncalls", 1)[1])
"""


def profile_run(args: list[str], backend: str = "as-is") -> str:
    proc = subprocess.run([sys.executable, "-c", PROFILE.format(backend=backend, args=args)], cwd=ROOT,
                          capture_output=True, text=True, check=True)
    text = "\n".join(ln for ln in proc.stdout.splitlines() if ln.strip())
    return "```\n" + text.replace(str(ROOT) + "/", "").replace(str(Path(os.__file__).parent) + "/", "") + "\n```"


# --- inference (one process per thread setting) --------------------------------------------------------------------

INFERENCE = """
import json, sys, time, statistics
import numpy as np
from bench.learning_common import ten_k_face_mesh
from core.learn.infer import as_torch, load_inference_model
from core.learn.predict import _GRAPH_CACHE, predict
mesh = ten_k_face_mesh()
out = {{"faces": mesh.n_faces, "edges": mesh.n_edges}}
def ms(fn, runs=7):
    fn(); t, c = [], []
    for _ in range(runs):
        a, b = time.perf_counter(), time.process_time(); fn()
        t.append(time.perf_counter() - a); c.append(time.process_time() - b)
    return [1000 * statistics.median(t), 1000 * statistics.median(c)]
for name in {models!r}:
    fast = load_inference_model(name)
    slow = as_torch(fast)
    row = {{}}
    for backend, model in (("numpy", fast), ("torch", slow)):
        def cold():
            _GRAPH_CACHE.pop(mesh, None); predict(mesh, model, threads={threads})
        row[backend] = {{"cold": ms(cold), "warm": ms(lambda: predict(mesh, model, threads={threads}))}}
    row["max_diff"] = float(np.abs(predict(mesh, fast) - predict(mesh, slow)).max())
    out[name] = row
print(json.dumps(out))
"""


def inference_table(runs: int) -> tuple[str, dict]:
    models = [os.path.relpath(MODEL, ROOT), os.path.relpath(BIG_MODEL, ROOT)]
    data, rows = {}, []
    for threads in (1, 2):  # predict(threads=): numpy's OpenBLAS threads or torch's intra-op threads
        proc = subprocess.run([sys.executable, "-c", INFERENCE.format(models=models, threads=threads)], cwd=ROOT,
                              capture_output=True, text=True, check=True)
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        data[f"{threads} threads"] = result
        for name in models:
            r = result[name]
            cells = [f"{r[b][k][0]:.0f} ({r[b][k][1]:.0f})" for b in ("numpy", "torch") for k in ("cold", "warm")]
            rows.append([f"`{name}`", str(threads), *cells, f"{r['max_diff']:.1e}"])
    mesh = f"{result['faces']}-face mesh ({result['edges']} edges)"
    header = ["model", "threads (`predict(threads=)`)", "numpy cold ms (CPU)", "numpy warm ms (CPU)",
              "torch cold ms (CPU)", "torch warm ms (CPU)", "max abs probability difference"]
    return (f"On the {mesh}: median wall ms of 7 calls after a warm-up, and in brackets median process CPU ms. Cold: "
            "features and dual graph built in the call; warm: cached.\n\n" + md_table(header, rows), data)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="timed runs per command (median; default 5)")
    ap.add_argument("--as", dest="backend", choices=("as-is", "numpy", "torch"),
                    help="(internal) run one graphseam command, given after --, with this model loader")
    ap.add_argument("--modules", help="(internal) with --as: write the heavy modules imported to this file")
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args(argv)
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    if a.backend:
        return run_as(a.backend, args, a.modules)
    if not BASE.is_file() or not MESH_3K.is_file():
        raise SystemExit(f"needs the MakeHuman meshes of {MAKEHUMAN}")
    started = time.perf_counter()
    m5 = os.path.relpath(ensure_5k_mesh(), ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        commands, data = command_table(Path(tmp), a.runs)
        info_args = ["info", os.path.relpath(BASE, ROOT)]
        unwrap_args = ["unwrap", m5, "--model", os.path.relpath(MODEL, ROOT), "--out", str(Path(tmp) / "p.obj")]
        sections = [
            ("`graphseam info` on the base mesh: imports", import_breakdown(info_args)),
            ("`graphseam info` on the base mesh: the run, cProfile", profile_run(info_args)),
            ("`graphseam unwrap --model` (numpy backend), 5k faces: imports",
             import_breakdown(unwrap_args, "numpy")),
            ("`graphseam unwrap --model` (numpy backend), 5k faces: the run, cProfile",
             profile_run(unwrap_args, "numpy")),
        ]
    inference, inference_data = inference_table(a.runs)
    text = "\n".join([
        "# Start-up: whole `graphseam` commands", "", f"Machine: {machine_note()}", "",
        f"Each command {a.runs} times in a fresh process after an untimed warm-up; median wall and CPU seconds "
        "(CPU: user + system of the process, the load-independent figure). Mesh of 5k faces: `" + m5 + "` "
        "(the MakeHuman base body through `graphseam decimate --faces 5000 --seed 0`). 'as shipped' is the command "
        "as it is; 'numpy backend' / 'torch backend' load the model with `core.learn.infer.load_numpy_model` / "
        "`core.learn.checkpoint.load_model` (the command before the numpy backend); a torch row is left out where "
        "the command as shipped already loads by torch (its last column says so).", "",
        commands, "", *[f"## {title}\n\n{body}\n" for title, body in sections],
        "## Inference, numpy and torch backends", "", inference, "",
        f"Whole run: {time.perf_counter() - started:.0f} s."]) + "\n"
    write_table("startup", text, {"commands": data, "inference": inference_data})
    return 0


if __name__ == "__main__":
    sys.exit(main())
