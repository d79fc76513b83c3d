"""App responsiveness on a 10k-face mesh: slider -> seams / UV view shown, open -> prediction shown, UI stalls
while a retrain runs. Prints a markdown table and writes bench/results/gui.md.

    python -m bench.gui.bench_gui [--runs 5] [--mesh MESH.obj] [--model DIR --name TABLE]

Without a display it re-runs itself under xvfb-run. Times are wall-clock from the user's action to the end of the
render that shows its result (the render itself included; Xvfb renders with Mesa's software OpenGL). The mesh is
the MakeHuman body decimated (seams kept) to 10000 faces when ../shared/data is present, else the demo character.
The model is ``--model``, else the bundled one when present, else an untrained network of the fast default
architecture (the same work per prediction). The only bench module that imports ``graphseam_gui`` (tests/test_bench_layering.py): it measures the app itself.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.common import machine_line, write_table
from bench.gui.display import ensure_display
from bench.synthetic import BASE_BODY, mh_body_10k

TARGETS = {"slider_seams": 0.100, "slider_uv": 0.300, "open_predict": 2.0, "stall": 0.100}


def bench_mesh(tmp: Path, override: str | None):
    from core.io.obj import write_obj

    if override:
        return Path(override), "given"
    if BASE_BODY.is_file():
        mesh = mh_body_10k()
        what = "MakeHuman body decimated to 10000 faces (seams kept)"
    else:
        from core.data.demo import demo_character

        mesh = demo_character(0)
        what = "demo character (../shared/data absent)"
    path = tmp / "bench10k.obj"
    write_obj(path, mesh)
    return path, what


def model_dir(tmp: Path):
    from graphseam_gui import pipeline

    bundled = pipeline.default_model_dir()
    if bundled is not None:
        return bundled, "bundled model"
    from core.learn.checkpoint import save_model
    from core.learn.config import FeatureConfig, ModelConfig
    from core.learn.models import build_model

    path = tmp / "untrained"
    save_model(path, build_model(FeatureConfig(), ModelConfig()))
    return path, "untrained fast-default network (no bundled model yet)"


class Probe:
    """Records when the first render that shows new seams / final seams / a new UV map finishes."""

    def __init__(self, window):
        self.window = window
        self.seams_at = self.uv_at = self.prob_at = self.final_at = self.seams_signal_at = self.refined_at = None
        self._shown_seams = self._shown_uv = None
        self.render_seconds: dict[str, list[float]] = {}
        doc = window.doc
        doc.probabilities_changed.connect(self._on_probabilities)
        self._wrap(window.view3d, "seams_at", self._after_3d)
        self._wrap(window.uv_view, "uv_at", self._after_uv)

    def _on_probabilities(self):
        # what counts for "open -> prediction shown" is the seams render after the prediction arrived
        self.prob_at = time.perf_counter()
        self.seams_at = self.uv_at = self.final_at = None

    def _after_3d(self, start, now):
        doc = self.window.doc
        if doc.seams is None or doc.seams is self._shown_seams:
            return
        self._shown_seams = doc.seams
        if self.seams_at is None:
            self.seams_at, self.seams_signal_at = now, start  # the seams were on the UI thread when it began
        if doc.seams_final and self.final_at is None:
            self.final_at = now

    def _after_uv(self, start, now):
        result = self.window.doc.unwrap_result
        if result is None or result is self._shown_uv:
            return
        self._shown_uv = result
        self.uv_at = self.uv_at or now
        if self.window.doc.unwrap_quality == "final" and self.refined_at is None:
            self.refined_at = now

    def _wrap(self, view, name, after):
        original = view.render_now

        def render_now():
            t = time.perf_counter()
            original()
            now = time.perf_counter()
            self.render_seconds.setdefault(name, []).append(now - t)
            after(t, now)

        view.render_now = render_now  # the views call self.render_now() for live and for coalesced renders

    def reset(self):
        self.seams_at = self.uv_at = self.prob_at = self.final_at = self.seams_signal_at = self.refined_at = None

    def wait(self, app, need_prob=False, timeout=60.0):
        from PySide6 import QtCore

        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            app.processEvents(QtCore.QEventLoop.AllEvents, 5)
            if self.seams_at and self.final_at and self.uv_at and self.refined_at and (self.prob_at or not need_prob):
                return True
        return False


def med(xs):
    return statistics.median(xs) if xs else float("nan")


def measure_open(app, window, probe, mesh_path, runs: int) -> dict:
    """Open the mesh ``runs`` times after a warm-up: open -> prediction shown, open -> UV view shown."""
    open_times, open_uv = [], []
    for run in range(runs + 1):
        probe.reset()
        t0 = time.perf_counter()
        assert window.open_path(mesh_path)
        if not probe.wait(app, need_prob=True):
            print("open: timed out", file=sys.stderr)
        if run:
            open_times.append(probe.seams_at - t0)
            open_uv.append(probe.uv_at - t0)
        window.doc.wait_idle()
    return {"open": open_times, "open_uv": open_uv}


def measure_slider(app, window, probe, runs: int) -> dict:
    """2 x ``runs`` threshold-slider moves (after a warm-up) between thresholds keeping about 4 % and 6 % of the
    edges (an untrained network is not calibrated): when the seams, final seams and UV maps were shown, and the
    document's stage timings."""
    import numpy as np
    from PySide6 import QtCore

    doc = window.doc
    t_lo, t_hi = (float(np.quantile(doc.probabilities, q)) for q in (0.94, 0.96))
    slider = window.controls.threshold.slider
    out = {k: [] for k in ("seams", "signal", "final", "uv", "refined", "post", "pre", "unwrap", "refine")}
    for run in range(2 * runs + 1):
        doc.wait_idle()
        QtCore.QThread.msleep(120)  # past the throttle's quiet interval: a fresh drag
        app.processEvents()
        probe.reset()
        value = round((t_lo if run % 2 else t_hi) * slider.maximum())
        t0 = time.perf_counter()
        slider.setValue(value)
        if not probe.wait(app):
            print("slider: timed out", file=sys.stderr)
            continue
        if run:
            for key, at in (("seams", probe.seams_at), ("signal", probe.seams_signal_at), ("final", probe.final_at),
                            ("uv", probe.uv_at), ("refined", probe.refined_at)):
                out[key].append(at - t0)
            out["post"].append(doc.timings["postprocess"])
            out["pre"].append(doc.timings.get("before DST", float("nan")))
            out["unwrap"].append(doc.timings["unwrap"])
            out["refine"].append(doc.timings.get("refine", float("nan")))
    doc.wait_idle()
    return out


def loop_gaps(app, seconds=None, until=None):
    """Gaps between the ticks of a 5 ms timer while the event loop runs (for ``seconds`` or ``until()``), and when
    each gap began."""
    import numpy as np
    from PySide6 import QtCore

    stamps = []
    timer = QtCore.QTimer()
    timer.setInterval(5)
    timer.timeout.connect(lambda: stamps.append(time.perf_counter()))
    timer.start()
    end = time.perf_counter() + (seconds or 1e9)
    while time.perf_counter() < end and (until is None or not until()):
        app.processEvents(QtCore.QEventLoop.AllEvents, 5)
    timer.stop()
    gaps = np.diff(stamps) if len(stamps) > 1 else np.zeros(1)
    return gaps, np.asarray(stamps[:-1])


def measure_retrain(app, window, epochs: int) -> dict:
    """Event-loop gaps idle and while a retrain of ``epochs`` epochs runs."""
    import numpy as np

    idle_gaps, _ = loop_gaps(app, seconds=2.0)
    window.style.add_current("bench10k")
    window.style.train_config_overrides = {"max_epochs": epochs, "patience": epochs, "max_seconds": None}
    outcome, epochs_at = [], []
    window.style.training_finished.connect(outcome.append)
    window.style.training_progress.connect(lambda _e: epochs_at.append(time.perf_counter()))
    t0 = time.perf_counter()
    assert window.style.retrain()
    train_gaps, starts = loop_gaps(app, until=lambda: bool(outcome))
    worst = np.argsort(train_gaps)[::-1][:3]
    return {"idle": idle_gaps, "train": train_gaps, "seconds": time.perf_counter() - t0,
            "outcome": outcome[0] if outcome else "?",
            "worst": ", ".join(f"{1000 * train_gaps[i]:.0f} ms at {starts[i] - t0:.2f} s" for i in worst),
            "epochs": ", ".join(f"{t - t0:.2f}" for t in epochs_at)}


def edit_clicks(window, n: int = 40, seed: int = 0) -> list[tuple[float, float]]:
    """Widget pixels of the midpoints of ``n`` edges of faces turned towards the camera (what an artist clicks)."""
    import numpy as np

    view, mesh = window.view3d, window.doc.mesh
    renderer, widget = view.plotter.renderer, view.plotter.interactor
    tri = mesh.vertices[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    facing = np.flatnonzero((normal * (np.array(view.plotter.camera.position) - tri.mean(1))).sum(1) > 0)
    out, ratio = [], widget.devicePixelRatioF()
    for f in np.random.default_rng(seed).choice(facing, n):
        renderer.SetWorldPoint(*tri[f, :2].mean(0), 1.0)
        renderer.WorldToDisplay()
        out.append((renderer.GetDisplayPoint()[0] / ratio, widget.height() - renderer.GetDisplayPoint()[1] / ratio))
    return out


def measure_retrain_edits(app, window, epochs: int, cancel_after: float | None, cap_s: float = 180.0) -> dict:
    """Event-loop gaps while a retrain runs and the artist edits (a click of the add or erase tool every 250 ms),
    cancelling after ``cancel_after`` s (None: the run ends and its model becomes active), until 2 s after the
    outcome (at most ``cap_s``)."""
    import numpy as np
    from PySide6 import QtCore

    doc, style, clicks, outcome = window.doc, window.style, edit_clicks(window), []
    style.train_config_overrides = {"max_epochs": epochs, "patience": epochs, "max_seconds": None}
    style.training_finished.connect(outcome.append)

    def click(i=iter(range(10**6))):
        k = next(i)
        window.tools.set_tool("erase" if k % 3 == 2 else "add")
        window.view3d.click(*clicks[k % len(clicks)])

    timer = QtCore.QTimer(interval=250, timeout=click)
    t0 = time.perf_counter()
    assert style.retrain()
    timer.start()
    if cancel_after is not None:
        QtCore.QTimer.singleShot(round(1000 * cancel_after), style.cancel)
    gaps, starts = loop_gaps(app, until=lambda: bool(outcome) or time.perf_counter() - t0 > cap_s)
    timer.stop()
    after, after_starts = loop_gaps(app, seconds=2.0)
    style.training_finished.disconnect(outcome.append)
    gaps, starts = np.r_[gaps, after], np.r_[starts, after_starts]
    worst = np.argsort(gaps)[::-1][:3]
    for step in (style.cancel, style.wait, doc.undo_stack.clear, lambda: window.tools.set_tool("view"), doc.wait_idle):
        step()  # ready for the next run: no training, no edits
    return {"gaps": gaps, "outcome": outcome[0] if outcome else "?", "seconds": time.perf_counter() - t0,
            "worst": ", ".join(f"{1000 * gaps[i]:.0f} ms at {starts[i] - t0:.2f} s" for i in worst)}


def measure_stalls(app, window, epochs: int, baseline: bool) -> dict:
    """The retrain-while-editing runs (to the end; cancelled after 10 s), with graphseam_gui.responsive's measures
    on ("after"), and with ``baseline`` also off ("before"), alternating."""
    from graphseam_gui.responsive import set_smoothing

    out: dict = {}
    for name, kind in [(m, k) for k in ("edited", "cancelled") for m in ("before", "after")[not baseline:]]:
        set_smoothing(window, name == "after")
        out.setdefault(name, {})[kind] = measure_retrain_edits(app, window, epochs if kind == "edited" else 1000,
                                                               None if kind == "edited" else 10.0)
    set_smoothing(window, True)
    return out


def stall_lines(stalls: dict) -> list[str]:
    import numpy as np

    return [f"Retrain while the artist edits (an add/erase click every 250 ms), {mode}: {name} ({r['seconds']:.1f} "
            f"s, outcome {r['outcome']}, until 2 s after it): max gap {1000 * r['gaps'].max():.0f} ms, 99th "
            f"percentile {1000 * np.quantile(r['gaps'], 0.99):.0f} ms; longest: {r['worst']} (after the click)."
            for mode, runs in stalls.items() for name, r in (("run to the end", runs["edited"]),
                                                              ("cancelled after 10 s", runs["cancelled"]))]


def report_text(args, mesh, mesh_what, model_what, opened, slid, trained, stalls, probe, predict_s) -> str:
    import numpy as np

    render_3d = probe.render_seconds.get("seams_at", [])
    render_uv = probe.render_seconds.get("uv_at", [])
    rows = [
        ("slider change -> seams shown (3D view; before DST)", med(slid["seams"]), TARGETS["slider_seams"],
         len(slid["seams"])),
        ("slider change -> final seams shown (after DST)", med(slid["final"]), TARGETS["slider_uv"],
         len(slid["final"])),
        ("slider change -> UV view shown", med(slid["uv"]), TARGETS["slider_uv"], len(slid["uv"])),
        ("slider change -> refined UV map shown (export quality)", med(slid["refined"]), None, len(slid["refined"])),
        ("open 10k-face OBJ -> prediction shown", med(opened["open"]), TARGETS["open_predict"], len(opened["open"])),
        ("max event-loop gap during retrain", float(trained["train"].max()), TARGETS["stall"], 1),
        *[(f"max event-loop gap during retrain while editing, then cancel ({mode})", max(
            float(r["gaps"].max()) for r in runs.values()), TARGETS["stall"], 2) for mode, runs in stalls.items()],
    ]
    lines = [
        "# GUI responsiveness (bench.gui.bench_gui)", "",
        f"Mesh: {mesh_what}: {mesh.n_faces} faces, {mesh.n_edges} edges. Model: {model_what}.",
        f"Machine: {machine_line()}; no GPU. Rendering: Xvfb + Mesa software OpenGL (llvmpipe), where every repaint "
        "of the window is composed in software. "
        f"Medians of {args.runs} runs (2x{args.runs} slider moves) after a warm-up.", "",
        "| measure | median (ms) | target (ms) | meets | runs |", "|---|---:|---:|:---:|---:|"]
    for name, value, target, n in rows:
        verdict = "-" if target is None else ("yes" if value <= target else "NO")
        lines.append(f"| {name} | {1000 * value:.0f} | {'-' if target is None else f'{1000 * target:.0f}'} "
                     f"| {verdict} | {n} |")
    gaps = trained["train"]
    lines += [
        "",
        "Stage times inside those (medians, ms): "
        f"predict {1000 * (predict_s or float('nan')):.0f}, postprocess before DST {1000 * med(slid['pre']):.0f}, "
        f"postprocess with DST {1000 * med(slid['post']):.0f}, "
        f"unwrap (preview) {1000 * med(slid['unwrap']):.0f}, refined map (SLIM, niced process) "
        f"{1000 * med(slid['refine']):.0f}.",
        f"Open -> UV view shown: median {1000 * med(opened['open_uv']):.0f} ms. Slider -> first seams on the UI "
        f"thread (start of their render): median {1000 * med(slid['signal']):.0f} ms; one render of the 3D view "
        f"{1000 * med(render_3d):.0f} ms, of the UV view {1000 * med(render_uv):.0f} ms (medians).",
        f"Event loop (5 ms timer): idle max gap {1000 * trained['idle'].max():.0f} ms; during a "
        f"{args.retrain_epochs}-epoch retrain ({trained['seconds']:.1f} s, outcome {trained['outcome']}) max gap "
        f"{1000 * gaps.max():.0f} ms, 99th percentile {1000 * np.quantile(gaps, 0.99):.0f} ms. "
        f"Longest gaps: {trained['worst']} (after the click; epochs reported at {trained['epochs']} s).",
        *stall_lines(stalls),
        "(before: graphseam_gui.responsive's measures off in the same run, as the app was before them; after: on.)",
        "The app shows the seams before DST as soon as they exist (threshold, skeleton, small-shell merge) and "
        "replaces them with the DST seams when those are done; the final-seams row has the 300 ms UV target.",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ensure_display(__spec__.name)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--mesh")
    parser.add_argument("--retrain-epochs", type=int, default=20)
    parser.add_argument("--stall-only", action="store_true", help="only the retrain stalls; print, write nothing")
    parser.add_argument("--baseline", action="store_true", help="also the stalls with the app's measures off")
    parser.add_argument("--model", help="model folder (default: the bundled one)")
    parser.add_argument("--name", default="gui", help="results table name (default gui)")
    args = parser.parse_args(argv)

    from PySide6 import QtWidgets

    tmp = Path(tempfile.mkdtemp(prefix="bench_gui_"))
    os.environ["GRAPHSEAM_HOME"] = str(tmp / "home")
    mesh_path, mesh_what = bench_mesh(tmp, args.mesh)
    mdir, model_what = (Path(args.model), f"`{args.model}`") if args.model else model_dir(tmp)

    from graphseam_gui.main_window import MainWindow

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    window = MainWindow(interactive=False, style_root=tmp / "style")
    window.show()
    assert window.doc.open_model(mdir)
    probe = Probe(window)
    opened = measure_open(app, window, probe, mesh_path, 0 if args.stall_only else args.runs)
    mesh, predict_s = window.doc.mesh, window.doc.timings.get("predict")
    slid = None if args.stall_only else measure_slider(app, window, probe, args.runs)
    trained = measure_retrain(app, window, args.retrain_epochs)
    stalls = measure_stalls(app, window, args.retrain_epochs, args.baseline)
    if args.stall_only:
        print(f"retrain alone: max gap {1000 * trained['train'].max():.0f} ms; {trained['worst']}")
        print("\n".join(stall_lines(stalls)))
        window.close()
        return 0
    write_table(args.name, report_text(args, mesh, mesh_what, model_what, opened, slid, trained, stalls, probe, predict_s))
    window.close()
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
