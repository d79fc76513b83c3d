"""Seam controls (slider + number box per parameter, DST, seam source, tools) and the stats panel.

Each control writes to the document (the tool rows: to the tool controller) and follows it back (signals blocked
while it does), so the two never loop.
"""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from .tools import TOOLS

SLIDER_STEPS = 1000


class SliderSpin(QtWidgets.QWidget):
    """A slider and a number box bound to one value in ``[lo, hi]``."""

    value_changed = QtCore.Signal(float)

    def __init__(self, lo: float, hi: float, decimals: int = 0, parent=None):
        super().__init__(parent)
        self.lo, self.hi, self.decimals = lo, hi, decimals
        layout = QtWidgets.QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.slider = QtWidgets.QSlider(QtCore.Qt.Horizontal)
        steps = SLIDER_STEPS if decimals else int(hi - lo)
        self.slider.setRange(0, steps)
        self.spin = QtWidgets.QDoubleSpinBox() if decimals else QtWidgets.QSpinBox()
        if decimals:
            self.spin.setDecimals(decimals)
            self.spin.setSingleStep(10 ** -decimals * 10)
        self.spin.setRange(lo, hi)
        self.spin.setKeyboardTracking(False)
        self.spin.setMinimumWidth(70)
        layout.addWidget(self.slider, 1)
        layout.addWidget(self.spin)
        self.slider.valueChanged.connect(self._from_slider)
        self.spin.valueChanged.connect(self._from_spin)

    def _steps(self) -> int:
        return self.slider.maximum()

    def _to_slider(self, value: float) -> int:
        return round((value - self.lo) / (self.hi - self.lo) * self._steps())

    def _from_slider(self, position: int) -> None:
        value = self.lo + position / self._steps() * (self.hi - self.lo)
        value = round(value, self.decimals) if self.decimals else int(round(value))
        with QtCore.QSignalBlocker(self.spin):
            self.spin.setValue(value)
        self.value_changed.emit(float(value))

    def _from_spin(self, value: float) -> None:
        with QtCore.QSignalBlocker(self.slider):
            self.slider.setValue(self._to_slider(value))
        self.value_changed.emit(float(value))

    def set_value(self, value: float) -> None:
        """Show ``value`` without emitting (the model is the source of truth)."""
        with QtCore.QSignalBlocker(self.slider), QtCore.QSignalBlocker(self.spin):
            self.spin.setValue(value if self.decimals else int(value))
            self.slider.setValue(self._to_slider(value))

    def value(self) -> float:
        return float(self.spin.value())


class ControlsPanel(QtWidgets.QWidget):
    def __init__(self, document, tools, parent=None):
        super().__init__(parent)
        self.doc = document
        self.tools = tools
        form = QtWidgets.QFormLayout(self)
        self.threshold = SliderSpin(0.0, 1.0, decimals=3)
        self.skeleton = SliderSpin(0, 10)
        self.min_shell = SliderSpin(0, 2000)
        self.dst = QtWidgets.QCheckBox("distortion Steiner tree (DST)")
        self.ends = QtWidgets.QCheckBox("close seam gaps, prune stubs")
        self.ends.setToolTip("close gaps of up to 2 edges between open seam ends and remove stubs of up to 2 edges "
                             "(docs/postprocess.md)")
        self.source = QtWidgets.QComboBox()
        self.source.addItems(["prediction", "labels"])
        self.shells = QtWidgets.QCheckBox("colour shells")
        form.addRow("seams from", self.source)
        form.addRow("threshold", self.threshold)
        form.addRow("skeleton distance", self.skeleton)
        form.addRow("min shell faces", self.min_shell)
        self.scale_note = QtWidgets.QLabel("")
        self.scale_note.setObjectName("scale_note")
        self.scale_note.setWordWrap(True)
        self.scale_note.setStyleSheet("QLabel { color: #8a8a8a; }")
        form.addRow(self.scale_note)
        form.addRow(self.dst)
        form.addRow(self.ends)
        form.addRow(self.shells)
        self.tool = QtWidgets.QComboBox()
        self.tool.addItems(list(TOOLS))
        self.brush = QtWidgets.QDoubleSpinBox()
        self.brush.setRange(0.5, 50.0)
        self.brush.setSuffix(" edge lengths")
        self.metric = QtWidgets.QComboBox()
        self.metric.addItems(["geodesic", "euclidean"])
        form.addRow("tool", self.tool)
        form.addRow("brush radius", self.brush)
        form.addRow("brush distance", self.metric)
        self.threshold.value_changed.connect(lambda v: document.set_settings(threshold=v))
        self.skeleton.value_changed.connect(lambda v: document.set_settings(skeleton_distance=int(v)))
        self.min_shell.value_changed.connect(lambda v: document.set_settings(min_shell_faces=int(v)))
        self.dst.toggled.connect(lambda on: document.set_settings(dst=on))
        self.ends.toggled.connect(lambda on: document.set_settings(seam_ends=on))
        self.source.currentTextChanged.connect(document.set_seam_source)
        self.shells.toggled.connect(tools.set_show_shells)
        self.tool.currentTextChanged.connect(tools.set_tool)
        self.brush.valueChanged.connect(lambda v: tools.set_brush(radius=v))
        self.metric.currentTextChanged.connect(lambda m: tools.set_brush(metric=m))
        document.settings_changed.connect(self.follow)
        tools.tool_changed.connect(self.follow)
        document.mesh_changed.connect(self.follow)
        self.follow()

    def follow(self) -> None:
        s, tools = self.doc.settings, self.tools
        self.threshold.set_value(s.threshold)
        self.skeleton.set_value(s.skeleton_distance)
        self.min_shell.set_value(s.min_shell_faces)
        for widget, setter in ((self.dst, lambda: self.dst.setChecked(s.dst)),
                               (self.ends, lambda: self.ends.setChecked(s.seam_ends)),
                               (self.source, lambda: self.source.setCurrentText(self.doc.seam_source)),
                               (self.shells, lambda: self.shells.setChecked(tools.show_shells)),
                               (self.tool, lambda: self.tool.setCurrentText(tools.tool)),
                               (self.brush, lambda: self.brush.setValue(tools.brush_radius)),
                               (self.metric, lambda: self.metric.setCurrentText(tools.brush_metric))):
            with QtCore.QSignalBlocker(widget):
                setter()
        # The label says only whether the sizes scale (it changes with the model, rarely); what they come to on the
        # open mesh is its tooltip: a word-wrapped label whose text changes with every mesh relays out the dock.
        params = s.postprocess_params()
        note = scale_note(params, None)
        if self.scale_note.text() != note:
            self.scale_note.setText(note)
        self.scale_note.setToolTip(scale_note(params, self.doc.mesh))


def scale_note(params, mesh) -> str:
    """What the size settings mean on ``mesh`` when the settings scale with the face count (``scale_faces``)."""
    if not params.scale_faces:
        return ""
    text = f"sizes are for {params.scale_faces:,} faces"
    if mesh is not None:
        here = params.for_mesh(mesh)
        text += (f"; on this mesh ({mesh.n_faces:,} faces): skeleton {here.skeleton_distance}, min shell "
                 f"{here.min_shell_faces} faces, gaps up to {here.max_gap} edges")
    return text


STAT_ROWS = (("shells", "shells", "{:d}"), ("seam_edges", "seam edges", "{:d}"),
             ("seam_length", "seam length", "{:.2f}"), ("area_distortion", "area distortion", "{:.4f}"),
             ("flips", "flips", "{:d}"), ("tpr", "TPR vs labels", "{:.2%}"), ("fpr", "FPR vs labels", "{:.3%}"),
             ("f1", "F1 vs labels", "{:.3f}"))


MAP_FIGURES = ("area_distortion", "flips")
"""Figures of the UV map itself: the live view's is a preview (LSCM), an export's is refined (SLIM), and the area
distortion differs a lot between them (0.79 against 0.10 for the artist seams on the 10k-face body)."""
PREVIEW_TIP = ("Figure of the live preview map (LSCM); the refined map (SLIM, what File > Export writes) replaces "
               "it when the seams stop changing, usually with much lower distortion.")


TIMING_NAMES = {"before DST": "seams", "postprocess": "+DST", "unwrap": "UV", "refine": "refined"}
"""Short names for the stats panel's one line of timings (the tooltip spells them out)."""


class StatsPanel(QtWidgets.QWidget):
    def __init__(self, document, parent=None):
        super().__init__(parent)
        self.doc = document
        form = QtWidgets.QFormLayout(self)
        self.values = {}
        for key, title, _fmt in STAT_ROWS:
            label = QtWidgets.QLabel("-")
            label.setObjectName(f"stat_{key}")
            label.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
            self.values[key] = label
            form.addRow(title, label)
        self.timing = QtWidgets.QLabel("")
        self.timing.setStyleSheet("color: gray")
        self.timing.setWordWrap(True)
        # room for two lines from the start: a label that grows later is clipped (or relayouts the panel)
        self.timing.setMinimumHeight(2 * self.timing.fontMetrics().lineSpacing() + 4)
        form.addRow(self.timing)
        for sig in (document.seams_changed, document.unwrap_changed, document.labels_changed):
            sig.connect(self.refresh)

    def refresh(self) -> None:
        stats = self.doc.stats()
        preview = self.doc.unwrap_quality == "preview"
        for key, _title, fmt in STAT_ROWS:
            value = stats.get(key)
            text = "-" if value is None else fmt.format(int(value) if "d" in fmt else value)
            if preview and key in MAP_FIGURES and value is not None:
                text += " (preview)"  # short: a label that widens the panel costs a relayout per slider move
            self.values[key].setText(text)
            self.values[key].setToolTip(PREVIEW_TIP if preview and key in MAP_FIGURES else "")
        t = self.doc.timings
        # Timings go in the tooltip and one wrapped line: text that resizes the panel forces a relayout that
        # re-renders both views before the next seams can be shown (measured: +70-150 ms per slider move).
        self.timing.setText("ms: " + ", ".join(f"{TIMING_NAMES.get(k, k)} {1000 * v:.0f}" for k, v in t.items()))
        self.timing.setToolTip("\n".join(f"{k}: {1000 * v:.0f} ms" for k, v in t.items()))
