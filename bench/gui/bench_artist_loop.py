"""The artist loop in the app, timed step by step: open a garment, correct its seams with the edit tools, Add current
(three garments), Retrain, open a fourth garment of the same style. Prints a markdown table and writes
bench/results/artist_loop.md (and .json).

    python -m bench.gui.bench_artist_loop [--epochs N] [--seconds S] [--spacing-ms 250]

The meshes are four MakeHuman suits from ../shared/data/makehuman/clothes (real artist meshes and UVs, one
artist's style: six shells each). The bundled model knows the MakeHuman body's seam style only, so its seams on
a suit are far from the suit's labels (its UV seams); the retrain must teach the style. After the app's start (the
first-launch character, as ``graphseam_gui.app`` opens it; not a step of the loop), the artist:

1. opens the fourth suit (:data:`HELD_OUT`) with the bundled model: F1 of the seams shown against its labels;
2. for each suit of :data:`STYLE_MESHES`: opens it; *Accept prediction*, erases the false seams (one erase edit
   per connected run of them) and traces the missing ones with the path tool (clicks on the 3D view where each
   waypoint vertex is in sight, else the path tool's edit, ``doc.add_path``, between the same vertices), an edit
   every ``--spacing-ms``, until the labels are the suit's UV seams exactly; *Add current*;
3. *Retrain* (the one-click retrain, ``core.learn.recipes.retrain()``, unless ``--epochs`` / ``--seconds``);
4. opens the fourth suit again: F1 with the retrained model.

Each step runs from the event loop while a 5 ms timer ticks, as ``bench.gui.bench_gui`` measures stalls: its max
gap is the longest the window processed no events. The target is 100 ms a step; the exit status is 1 when a step
of the loop exceeds it (after writing the table). Without a display it re-runs itself under xvfb-run.
``tests/gui/test_artist_loop.py`` runs the same scenario (these functions).
"""

from __future__ import annotations

import argparse
import functools
import os
import shutil
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from bench.common import DATA, machine_line, write_table
from bench.gui.display import ensure_display

CLOTHES = DATA / "makehuman" / "clothes"
STYLE_MESHES = ("female_sportsuit01", "male_casualsuit02", "male_casualsuit04")
HELD_OUT = "female_casualsuit01"
STALL_TARGET_S = 0.100
TICK_MS = 5


def garment_path(name: str) -> Path:
    return CLOTHES / name / f"{name}.obj"


@dataclass
class Step:
    """One step of the loop: what it did, how long until the app was idle again, the event loop's gaps meanwhile."""

    name: str
    mesh: str
    actions: int
    seconds: float
    max_gap: float
    p99_gap: float
    worst_at: float  # seconds after the step began when its longest gap began
    note: str = ""
    in_loop: bool = True  # False: the app's start, before the artist's first action


def idle(window) -> bool:
    """No job pending or running (the refined map included) and no throttled display still to come."""
    return window.doc.scheduler.idle and not any(pending() for pending in window.doc.pending_display)


def run_step(app, name: str, mesh: str, actions, until, spacing_ms: int = 0, timeout_s: float = 600.0,
             note: str = "") -> Step:
    """Run ``actions`` one by one from the event loop (``spacing_ms`` apart, as an artist's clicks), then let the
    loop run until ``until()``; a 5 ms timer meanwhile records when the loop ran (``bench_gui.loop_gaps``'s
    measure, in a real event loop that waits for events instead of spinning a core)."""
    from PySide6 import QtCore

    stamps, queue, started, done = [], list(actions), [], []
    loop = QtCore.QEventLoop()

    def tick():
        stamps.append(time.perf_counter())
        if started and not queue and not done and until():
            done.append(stamps[-1])
            loop.quit()

    def next_action():
        started.append(time.perf_counter())
        queue.pop(0)()
        if queue:
            QtCore.QTimer.singleShot(spacing_ms, next_action)

    timer = QtCore.QTimer(interval=TICK_MS, timerType=QtCore.Qt.PreciseTimer)
    timer.timeout.connect(tick)
    timer.start()
    QtCore.QTimer.singleShot(4 * TICK_MS, next_action)  # a few ticks first: the first action's gap is seen
    QtCore.QTimer.singleShot(round(1000 * timeout_s), loop.quit)
    loop.exec()
    timer.stop()
    if not done:
        raise TimeoutError(f"{name} ({mesh}): not done after {timeout_s:.0f} s")
    stamps = np.asarray(stamps)
    gaps = np.diff(stamps)
    worst = int(np.argmax(gaps))
    return Step(name, mesh, len(actions), done[0] - started[0], float(gaps.max()), float(np.quantile(gaps, 0.99)),
                float(stamps[worst] - started[0]), note)


def open_step(app, window, name: str, label: str) -> Step:
    """Open the garment ``name`` (File > Open), until its prediction, seams and refined map are shown; the note
    says how long ``Document.set_mesh`` (the new mesh into the document and the views) held the UI thread."""
    path, doc, spent = garment_path(name), window.doc, []

    def set_mesh(*args, _set_mesh=doc.set_mesh):
        start = time.perf_counter()
        _set_mesh(*args)
        spent.append(time.perf_counter() - start)

    doc.set_mesh = set_mesh  # timed, as bench_gui's Probe times the views' renders
    try:
        step = run_step(app, label, name, [lambda: window.open_path(path)],
                        lambda: doc.mesh_path == path and doc.probabilities is not None and idle(window))
    finally:
        del doc.set_mesh  # the class's method again
    step.note = f"Document.set_mesh {1000 * sum(spent):.0f} ms"
    return step


def start_step(app, window) -> Step:
    """What the app does as it starts (graphseam_gui.app): the first-launch character, predicted by the bundled
    model (its first prediction and renders warm the worker and the OpenGL pipeline). Before the artist's loop."""
    return replace(run_step(app, "app start: first-launch character", "first launch", [window.open_first_launch],
                            lambda: window.doc.probabilities is not None and idle(window)), in_loop=False)


def shown_f1(window) -> float:
    """F1 of the seams shown (the post-processed prediction) against the mesh's labels: the stats panel's."""
    return float(window.doc.stats()["f1"])


# --- the correction: accept, erase the false seams, trace the missing ones -------------------------------------

def chains(mesh, mask: np.ndarray) -> list[list[int]]:
    """Vertex sequences covering the edges of ``mask`` once: runs between vertices whose degree among those edges
    is not 2 (a closed loop starts and ends at one vertex)."""
    adjacent = defaultdict(list)
    for e in np.flatnonzero(mask):
        a, b = (int(v) for v in mesh.edges[e])
        adjacent[a].append((b, int(e)))
        adjacent[b].append((a, int(e)))
    used, out = set(), []
    for start in [v for v in adjacent if len(adjacent[v]) != 2] + list(adjacent):
        for first, edge in adjacent[start]:
            if edge in used:
                continue
            used.add(edge)
            path = [start, first]
            while len(adjacent[path[-1]]) == 2:
                step = [(v, f) for v, f in adjacent[path[-1]] if f not in used]
                if not step:
                    break
                used.add(step[0][1])
                path.append(step[0][0])
            out.append(path)
    return out


def waypoints(mesh, chain: list[int]) -> list[int]:
    """The fewest vertices of ``chain`` (greedily) whose consecutive shortest paths (the path tool's) are exactly
    the chain's edges."""
    from core.mesh import edge_ids
    from core.seams.edits import shortest_path_edges

    edges = edge_ids(mesh, np.column_stack([chain[:-1], chain[1:]]))

    def exact(i, j):
        return set(shortest_path_edges(mesh, chain[i], chain[j]).tolist()) == set(edges[i:j].tolist())

    out, i = [chain[0]], 0
    while i < len(chain) - 1:
        j = i + 1
        while j + 1 < len(chain) and exact(i, j + 1):
            j += 1
        out.append(chain[j])
        i = j
    return out


def runs_of(mesh, edge_ids: np.ndarray) -> np.ndarray:
    """For each of ``edge_ids``, which connected run of those edges it belongs to (what one brush or a few erase
    clicks remove)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = mesh.edges[edge_ids].T
    graph = coo_matrix((np.ones(len(edge_ids)), (a, b)), shape=(mesh.n_vertices,) * 2)
    _, vertex_run = connected_components(graph, directed=False)
    return vertex_run[a]


def vertex_pixel(view, vertex: int) -> tuple[int, int]:
    """The widget pixel a vertex of the 3D view's mesh is drawn at."""
    renderer = view.plotter.renderer
    renderer.SetWorldPoint(*view.doc.mesh.vertices[vertex], 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    ratio = view.plotter.interactor.devicePixelRatioF()
    return round(x / ratio), round(view.plotter.interactor.height() - y / ratio)


def qtest_click(widget, x: int, y: int) -> None:
    from PySide6 import QtCore
    from PySide6.QtTest import QTest

    QTest.mouseClick(widget, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier, QtCore.QPoint(x, y))


def correction_actions(window, truth: np.ndarray, click=qtest_click) -> tuple[list, dict]:
    """The artist's edits that turn the shown seams into ``truth``: Accept prediction, one erase per connected run
    of false seams, then each missing run traced with the path tool: clicks on its waypoints when every one of them
    picks that vertex in the 3D view as it stands, else ``doc.add_path`` between them (what the tool does after
    its picks). Returns the actions and their counts."""
    doc, view = window.doc, window.view3d
    mesh = doc.mesh
    accepted = doc.seams & mesh.topology.interior
    actions = [window.actions["accept"].trigger]
    false = np.flatnonzero(accepted & ~truth)
    of_edge = runs_of(mesh, false)
    for run in np.unique(of_edge):
        actions.append(functools.partial(doc.add_edges, false[of_edge == run], False))
    counts = {"erase edits": len(actions) - 1, "path clicks": 0, "path edits": 0}
    actions.append(window.actions["tool_path"].trigger)
    widget = view.plotter.interactor
    for run in chains(mesh, truth & ~accepted):
        points = waypoints(mesh, run)
        pixels = [vertex_pixel(view, v) for v in points]
        if all(view.pick_vertex(*p) == v for p, v in zip(pixels, points)):
            actions.append(window.actions["clear_path"].trigger)
            actions += [functools.partial(click, widget, *p) for p in pixels]
            counts["path clicks"] += len(pixels)
        else:
            actions += [functools.partial(doc.add_path, a, b) for a, b in zip(points, points[1:])]
            counts["path edits"] += len(points) - 1
    actions += [window.actions["clear_path"].trigger, window.actions["tool_view"].trigger]
    return actions, counts


def label_one(app, window, name: str, spacing_ms: int, click=qtest_click) -> tuple[list[Step], dict]:
    """Open ``name``, correct its seams to its labels, Add current. Returns the steps and figures."""
    opened = open_step(app, window, name, "open")
    truth = window.doc.labels.copy()
    figures = {"bundled_f1": shown_f1(window), "label_edges": int(truth.sum())}
    actions, counts = correction_actions(window, truth, click)
    note = ", ".join(f"{v} {k}" for k, v in counts.items())
    corrected = run_step(app, "correct seams", name, actions, lambda: idle(window), spacing_ms, note=note)
    figures.update(counts, exact=bool(np.array_equal(window.doc.labels, truth)))
    entries = len(window.style.entries())
    added = run_step(app, "Add current", name, [window.style_panel.add_button.click],
                     lambda: len(window.style.entries()) > entries and idle(window))
    return [opened, corrected, added], figures


def retrain_step(app, window, overrides: dict | None) -> tuple[Step, str]:
    """Retrain on the style set (the panel's button) until the new model's seams of the current mesh are shown."""
    style, outcome = window.style, []
    style.train_config_overrides = dict(overrides or {})
    style.training_finished.connect(outcome.append)
    step = run_step(app, "Retrain", "style set (3 suits)", [window.style_panel.retrain_button.click],
                    lambda: bool(outcome) and idle(window))
    style.training_finished.disconnect(outcome.append)
    return step, outcome[0]


def run_scenario(app, window, overrides: dict | None = None, spacing_ms: int = 250, click=qtest_click) -> dict:
    """The whole loop on ``window`` (the bundled model active, an empty style set open). Returns the steps (as
    :class:`Step`), the held-out F1 before and after, the retrain's outcome and each style mesh's figures."""
    steps = [start_step(app, window), open_step(app, window, HELD_OUT, "open held-out (bundled model)")]
    before = shown_f1(window)
    meshes = {}
    for name in STYLE_MESHES:
        done, meshes[name] = label_one(app, window, name, spacing_ms, click)
        steps += done
    step, outcome = retrain_step(app, window, overrides)
    steps.append(step)
    model = window.style.style_set.active_model
    meta = model.metadata if model else {}
    steps.append(open_step(app, window, HELD_OUT, "open held-out (retrained model)"))
    return {"steps": steps, "f1_before": before, "f1_after": shown_f1(window), "outcome": outcome, "meshes": meshes,
            "model": model and model.name, "val_f1": (meta.get("best") or {}).get("val_f1"),
            **{k: meta.get(k) for k in ("epochs_run", "stop_reason", "train_seconds")},
            "labels_exact": all(m["exact"] for m in meshes.values())}


# --- the benchmark -------------------------------------------------------------------------------------------------

def retrain_text(overrides: dict) -> str:
    from core.learn import recipes

    c = recipes.few_shot()
    extra = f", with {overrides}" if overrides else ""
    return (f"the one-click retrain (`core.learn.retrain`{extra}: the active model fine-tuned with the few-shot "
            f"recipe, lr {c.lr:g}, {f'{c.max_seconds:.0f} s' if c.max_seconds else 'no time limit'}; with a "
            f"validation entry also the fast network from scratch, the better by validation F1 kept)")


def over_target(result: dict, bound_s: float = STALL_TARGET_S) -> list[Step]:
    """The loop's steps whose longest event-loop gap exceeds ``bound_s``."""
    return [s for s in result["steps"] if s.in_loop and s.max_gap > bound_s]


def report_text(result: dict, overrides: dict, spacing_ms: int, seconds: float) -> str:
    rows = [f"| {s.name} | {s.mesh} | {s.actions}{f' ({s.note})' if s.note else ''} | {s.seconds:.2f} | "
            f"{1000 * s.max_gap:.0f} | {1000 * s.p99_gap:.0f} | {s.worst_at:.2f} | "
            f"{('yes' if s.max_gap <= STALL_TARGET_S else 'NO') if s.in_loop else '(app start)'} |"
            for s in result["steps"]]
    meshes = "; ".join(f"{n}: {m['label_edges']} label edges, bundled-model F1 {m['bundled_f1']:.3f}"
                       for n, m in result["meshes"].items())
    worst = max((s for s in result["steps"] if s.in_loop), key=lambda s: s.max_gap)
    val, before, after = result["val_f1"], result["f1_before"], result["f1_after"]
    return "\n".join([
        "# The artist loop in the app (bench.gui.bench_artist_loop)", "",
        f"Style: MakeHuman suits (../shared/data/makehuman/clothes, real artist UVs). Style set: "
        f"{', '.join(STYLE_MESHES)} (the last held out for validation by the retrain); the fourth suit: {HELD_OUT}. "
        f"Model before: the bundled one (MakeHuman body style), its tuned post-processing settings on the controls "
        f"throughout. Retrain: {retrain_text(overrides)}. Machine: {machine_line()}; Xvfb + Mesa software OpenGL.", "",
        f"**F1 of {HELD_OUT}'s seams against its labels** (the seams shown, post-processed; the stats panel's "
        f"figure): **{before:.3f} before the retrain, {after:.3f} after** ({after - before:+.3f}). Retrain: outcome "
        f"{result['outcome']}, {result['epochs_run']} epochs ({result['stop_reason']}), "
        f"{result['train_seconds'] or float('nan'):.1f} s of training, validation F1 "
        f"{'-' if val is None else f'{val:.3f}'}.", "",
        f"Style meshes: {meshes}. After the corrections the labels were the UV seams exactly: "
        f"{'yes' if result['labels_exact'] else 'NO'}.", "",
        f"Each step ran from the event loop with a {TICK_MS} ms timer ticking, from its first action until the app "
        f"was idle again (prediction, seams, preview and refined UV maps shown); edits one every {spacing_ms} ms. "
        f"Max gap: the longest the window processed no events (target {1000 * STALL_TARGET_S:.0f} ms); worst at: "
        "seconds into the step when it began. The first row is the app's start (graphseam_gui.app opens the "
        "first-launch character), before the artist's first action.", "",
        "| step | mesh | actions | seconds | max gap (ms) | 99th pct gap (ms) | worst at (s) | <= 100 ms |",
        "|---|---|---|---:|---:|---:|---:|:---:|", *rows, "",
        f"Longest gap of the loop: {1000 * worst.max_gap:.0f} ms ({worst.name}, {worst.mesh}); steps over the "
        f"target: {', '.join(f'{s.name} ({s.mesh})' for s in over_target(result)) or 'none'}. "
        f"Whole run: {seconds:.0f} s.",
    ]) + "\n"


def main(argv=None) -> int:
    ensure_display(__spec__.name)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, help="retrain at most this many epochs (default: the app's)")
    parser.add_argument("--seconds", type=float, help="retrain budget in seconds (default: the app's)")
    parser.add_argument("--spacing-ms", type=int, default=250, help="between two edits of the correction")
    args = parser.parse_args(argv)
    missing = [n for n in (*STYLE_MESHES, HELD_OUT) if not garment_path(n).is_file()]
    if missing:
        sys.exit(f"bench_artist_loop needs the MakeHuman suits under {CLOTHES} (missing: {', '.join(missing)})")
    overrides = {k: v for k, v in (("max_epochs", args.epochs), ("patience", args.epochs and min(args.epochs, 15)),
                                   ("max_seconds", args.seconds)) if v}

    tmp = Path(tempfile.mkdtemp(prefix="bench_artist_loop_"))
    os.environ["GRAPHSEAM_HOME"] = str(tmp / "home")
    from PySide6 import QtWidgets

    from graphseam_gui import pipeline
    from graphseam_gui.main_window import MainWindow

    if pipeline.default_model_dir() is None:
        sys.exit("bench_artist_loop needs the bundled model (resources/models/default)")
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    window = MainWindow(interactive=False, style_root=tmp / "style")
    window.show()
    assert window.doc.open_model(pipeline.default_model_dir())
    start = time.perf_counter()
    result, seconds = run_scenario(app, window, overrides, args.spacing_ms), time.perf_counter() - start
    data = {**{k: v for k, v in result.items() if k != "steps"}, "steps": [asdict(s) for s in result["steps"]],
            "overrides": overrides, "spacing_ms": args.spacing_ms, "seconds": seconds}
    write_table("artist_loop", report_text(result, overrides, args.spacing_ms, seconds), data)
    window.doc.undo_stack.clear()  # nothing of the scenario's edits is worth keeping
    window.close()
    shutil.rmtree(tmp, ignore_errors=True)
    slow = "; ".join(f"{s.name} ({s.mesh}): {1000 * s.max_gap:.0f} ms" for s in over_target(result))
    if slow:  # the bench's assertion: no step of the loop blocks the window over 100 ms
        print(f"bench_artist_loop: steps over the {1000 * STALL_TARGET_S:.0f} ms target: {slow}", file=sys.stderr)
    return 1 if slow else 0


if __name__ == "__main__":
    sys.exit(main())
