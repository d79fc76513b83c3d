"""App responsiveness on a 10k-face mesh: slider -> seams / UV view shown, open -> prediction shown, UI stalls
while a retrain runs. Prints a markdown table and writes bench/results/gui.md.

    python bench/bench_gui.py [--runs 5] [--mesh MESH.obj]

Without a display it re-runs itself under xvfb-run. Times are wall-clock from the user's action to the end of the
render that shows its result (the render itself included; Xvfb renders with Mesa's software OpenGL). The mesh is
the MakeHuman body decimated (seams kept) to 10000 faces when ../shared/data is present, else the demo character.
The model is the bundled one when present, else an untrained network of the fast default architecture (the same
work per prediction).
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGETS = {"slider_seams": 0.100, "slider_uv": 0.300, "open_predict": 2.0, "stall": 0.100}


def ensure_display() -> None:
    if os.environ.get("DISPLAY") or os.environ.get("GRAPHSEAM_BENCH_CHILD"):
        return
    if shutil.which("xvfb-run") is None:
        sys.exit("bench_gui needs a display or xvfb-run")
    os.environ["GRAPHSEAM_BENCH_CHILD"] = "1"
    os.execvp("xvfb-run", ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", sys.executable, *sys.argv])


def bench_mesh(tmp: Path, override: str | None):
    from core.io import load_mesh
    from core.io.obj import write_obj

    if override:
        return Path(override), "given"
    base = ROOT.parent / "shared" / "data" / "makehuman" / "base" / "base.obj"
    if base.is_file():
        from core.data.decimate import decimate

        body = load_mesh(base, group="body")
        mesh = decimate(body, 10000, seed=0)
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

        view.render_now = render_now  # the views call self.render_now() for live results
        view._render_timer.timeout.disconnect()
        view._render_timer.timeout.connect(render_now)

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


def main() -> int:
    ensure_display()
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--mesh")
    parser.add_argument("--retrain-epochs", type=int, default=20)
    args = parser.parse_args()

    import numpy as np
    from PySide6 import QtCore, QtWidgets

    tmp = Path(tempfile.mkdtemp(prefix="bench_gui_"))
    os.environ["GRAPHSEAM_HOME"] = str(tmp / "home")
    mesh_path, mesh_what = bench_mesh(tmp, args.mesh)
    mdir, model_what = model_dir(tmp)

    from graphseam_gui.main_window import MainWindow
    from tables import machine_line, write_table

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    window = MainWindow(interactive=False, style_root=tmp / "style")
    window.show()
    assert window.doc.open_model(mdir)
    probe = Probe(window)
    doc = window.doc

    # --- open a 10k-face OBJ and show its prediction (warm-up first) ---
    open_times, open_uv = [], []
    for run in range(args.runs + 1):
        probe.reset()
        t0 = time.perf_counter()
        assert window.open_path(mesh_path)
        if not probe.wait(app, need_prob=True):
            print("open: timed out", file=sys.stderr)
        if run:
            open_times.append(probe.seams_at - t0)
            open_uv.append(probe.uv_at - t0)
        doc.wait_idle()
    mesh = doc.mesh
    # a threshold that keeps about 5% of the edges (an untrained network is not calibrated)
    probs = doc.probabilities
    t_lo, t_hi = (float(np.quantile(probs, q)) for q in (0.94, 0.96))
    stages = {"predict": doc.timings.get("predict")}

    # --- slider changes ---
    slider = window.controls.threshold.slider
    seam_times, final_times, uv_times, post_t, unwrap_t, pre_t, signal_t = [], [], [], [], [], [], []
    refined_times, refine_t = [], []
    for run in range(2 * args.runs + 1):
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
            seam_times.append(probe.seams_at - t0)
            signal_t.append(probe.seams_signal_at - t0)
            final_times.append(probe.final_at - t0)
            uv_times.append(probe.uv_at - t0)
            refined_times.append(probe.refined_at - t0)
            post_t.append(doc.timings["postprocess"])
            pre_t.append(doc.timings.get("before DST", float("nan")))
            unwrap_t.append(doc.timings["unwrap"])
            refine_t.append(doc.timings.get("refine", float("nan")))
    doc.wait_idle()

    # --- event-loop latency while a retrain runs ---
    def loop_gaps(seconds=None, until=None):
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
        loop_gaps.starts = np.asarray(stamps[:-1])  # when each gap began
        return gaps

    idle_gaps = loop_gaps(seconds=2.0)
    window.style.add_current("bench10k")
    window.style.train_config_overrides = {"max_epochs": args.retrain_epochs, "patience": args.retrain_epochs,
                                           "max_seconds": None}
    outcome, epochs_at = [], []
    window.style.training_finished.connect(outcome.append)
    window.style.training_progress.connect(lambda _e: epochs_at.append(time.perf_counter()))
    t0 = time.perf_counter()
    assert window.style.retrain()
    train_gaps = loop_gaps(until=lambda: bool(outcome))
    train_seconds = time.perf_counter() - t0
    worst = np.argsort(train_gaps)[::-1][:3]
    worst_text = ", ".join(f"{1000 * train_gaps[i]:.0f} ms at {loop_gaps.starts[i] - t0:.2f} s" for i in worst)
    epochs_text = ", ".join(f"{t - t0:.2f}" for t in epochs_at)

    def med(xs):
        return statistics.median(xs) if xs else float("nan")

    render_3d = probe.render_seconds.get("seams_at", [])
    render_uv = probe.render_seconds.get("uv_at", [])
    rows = [
        ("slider change -> seams shown (3D view; before DST)", med(seam_times), TARGETS["slider_seams"],
         len(seam_times)),
        ("slider change -> final seams shown (after DST)", med(final_times), TARGETS["slider_uv"], len(final_times)),
        ("slider change -> UV view shown", med(uv_times), TARGETS["slider_uv"], len(uv_times)),
        ("slider change -> refined UV map shown (export quality)", med(refined_times), None, len(refined_times)),
        ("open 10k-face OBJ -> prediction shown", med(open_times), TARGETS["open_predict"], len(open_times)),
        ("max event-loop gap during retrain", float(train_gaps.max()), TARGETS["stall"], 1),
    ]
    lines = [
        "# GUI responsiveness (bench/bench_gui.py)",
        "",
        f"Mesh: {mesh_what}: {mesh.n_faces} faces, {mesh.n_edges} edges. Model: {model_what}.",
        f"Machine: {machine_line()}; no GPU. Rendering: Xvfb + Mesa software OpenGL (llvmpipe), where every repaint of the window is composed in "
        "software. "
        f"Medians of {args.runs} runs (2x{args.runs} slider moves) after a warm-up.",
        "",
        "| measure | median (ms) | target (ms) | meets | runs |",
        "|---|---:|---:|:---:|---:|",
    ]
    for name, value, target, n in rows:
        verdict = "-" if target is None else ("yes" if value <= target else "NO")
        lines.append(f"| {name} | {1000 * value:.0f} | {'-' if target is None else f'{1000 * target:.0f}'} "
                     f"| {verdict} | {n} |")
    lines += [
        "",
        "Stage times inside those (medians, ms): "
        f"predict {1000 * (stages['predict'] or float('nan')):.0f}, postprocess before DST {1000 * med(pre_t):.0f}, "
        f"postprocess with DST {1000 * med(post_t):.0f}, "
        f"unwrap (preview) {1000 * med(unwrap_t):.0f}, refined map (SLIM, niced process) {1000 * med(refine_t):.0f}.",
        f"Open -> UV view shown: median {1000 * med(open_uv):.0f} ms. Slider -> first seams on the UI thread (start of their render): "
        f"median {1000 * med(signal_t):.0f} ms; one render of the 3D view {1000 * med(render_3d):.0f} ms, "
        f"of the UV view {1000 * med(render_uv):.0f} ms (medians).",
        f"Event loop (5 ms timer): idle max gap {1000 * idle_gaps.max():.0f} ms; during a {args.retrain_epochs}-epoch "
        f"retrain ({train_seconds:.1f} s, outcome {outcome[0] if outcome else '?'}) max gap "
        f"{1000 * train_gaps.max():.0f} ms, 99th percentile {1000 * np.quantile(train_gaps, 0.99):.0f} ms. "
        f"Longest gaps: {worst_text} (after the click; epochs reported at {epochs_text} s).",
        "The app shows the seams before DST as soon as they exist (threshold, skeleton, small-shell merge) and "
        "replaces them with the DST seams when those are done; the final-seams row has the 300 ms UV target.",
    ]
    text = "\n".join(lines) + "\n"
    write_table("gui", text)
    window.close()
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
