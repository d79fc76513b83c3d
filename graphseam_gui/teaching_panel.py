"""The model-confidence panel: how like the style set the open mesh is, and the regions where a correction
would teach the model most (``core.learn.familiarity``), stepped through with Previous / Next (the 3D view frames
each one and draws its edges in the teaching colour)."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

WARNING_STYLE = "QLabel { color: #1a1a1a; background: #ffd54f; padding: 4px; border-radius: 3px; }"


class TeachingPanel(QtWidgets.QWidget):
    def __init__(self, document, parent=None):
        super().__init__(parent)
        self.doc = document
        layout = QtWidgets.QVBoxLayout(self)
        self.summary = QtWidgets.QLabel("no prediction yet")
        self.summary.setObjectName("familiarity_summary")
        self.summary.setWordWrap(True)
        layout.addWidget(self.summary)
        row = QtWidgets.QHBoxLayout()
        self.previous_button = QtWidgets.QPushButton("< Previous")
        self.next_button = QtWidgets.QPushButton("Next >")
        self.next_button.setObjectName("teach_next")
        for b in (self.previous_button, self.next_button):
            b.setToolTip("Step through the regions where correcting the seams would teach the model most "
                         "(uncertain predictions, or geometry unlike the style set)")
            row.addWidget(b)
        layout.addLayout(row)
        self.where = QtWidgets.QLabel("")
        self.where.setObjectName("teach_where")
        self.where.setWordWrap(True)
        layout.addWidget(self.where)
        self.previous_button.clicked.connect(lambda: self.doc.step_teaching(-1))
        self.next_button.clicked.connect(lambda: self.doc.step_teaching(1))
        # Deferred to its own turn of the event loop: the prediction's views render first, so relaying out the
        # dock for the new text never adds to the same stall (bench/results/artist_loop.md).
        document.familiarity_changed.connect(lambda: QtCore.QTimer.singleShot(0, self.refresh))
        document.teach_changed.connect(self.on_region)
        self.refresh()

    def refresh(self) -> None:
        found = self.doc.familiarity
        if found is None:
            text = ("no prediction yet" if self.doc.model is None or self.doc.probabilities is None
                    else "the model carries no familiarity reference")
        else:
            text = found.line("the style set", sentences=True)
        style = WARNING_STYLE if found is not None and found.flagged else ""
        # Only what changed: a style sheet set again re-polishes the widget, tens of ms on the UI thread.
        if self.summary.styleSheet() != style:
            self.summary.setStyleSheet(style)
        if self.summary.text() != text:
            self.summary.setText(text)
        n = len(self.doc.teaching_regions)
        for b in (self.previous_button, self.next_button):
            if b.isEnabled() != (n > 0):
                b.setEnabled(n > 0)
        where = f"{n} region(s) to check" if n else ("" if found is None else "nothing uncertain")
        if self.where.text() != where:
            self.where.setText(where)

    def on_region(self, index: int) -> None:
        regions = self.doc.teaching_regions
        if 0 <= index < len(regions):
            self.where.setText(f"region {index + 1} of {len(regions)}: {len(regions[index].edges)} edges")
        else:
            self.refresh()

