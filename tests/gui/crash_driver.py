"""The app under continuous editing, to be killed (-9) by tests/gui/test_crash_recovery.py.

    python -m tests.gui.crash_driver LOG [--model DIR] [--seed N] [--min-s 0.3] [--max-s 0.9]

Builds the real main window on the demo character (not interactive: it never asks), then edits it through the
document's edit API at a steady random pace: each edit adds a seam on an edge that has none, or erases one, never
the same edge twice, so that every edit is visible in the labels on its own. Each edit is logged to LOG as a JSON
line (``{"t": wall-clock time after the edit, "n", "edge", "value"}``) with flush and fsync before the next one;
the first line is ``{"ready": time}``. The autosave is the app's own (``$GRAPHSEAM_HOME/recovery/recovery.npz``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log")
    parser.add_argument("--model")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--min-s", type=float, default=0.3)
    parser.add_argument("--max-s", type=float, default=0.9)
    args = parser.parse_args(argv)

    from PySide6 import QtCore, QtWidgets

    from graphseam_gui.main_window import MainWindow

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = MainWindow(interactive=False, style_root=os.path.join(os.environ["GRAPHSEAM_HOME"], "style"))
    if args.model:
        window.doc.open_model(args.model)
    window.show()
    window.open_demo()
    doc = window.doc
    doc.wait_idle(60000)
    rng = np.random.default_rng(args.seed)
    interior = np.flatnonzero(doc.mesh.topology.interior)
    order = iter(rng.permutation(interior))
    log = open(args.log, "a", encoding="utf-8")

    def write(record: dict) -> None:
        log.write(json.dumps(record) + "\n")
        log.flush()
        os.fsync(log.fileno())

    def edit(n=iter(range(10**9))) -> None:
        k, edge = next(n), int(next(order))
        value = not bool(doc.editable_labels()[edge])  # add where there is no seam, erase where there is one
        doc.add_edges([edge], value)
        write({"t": time.time(), "n": k, "edge": edge, "value": value})
        QtCore.QTimer.singleShot(round(1000 * rng.uniform(args.min_s, args.max_s)), edit)

    write({"ready": time.time()})
    QtCore.QTimer.singleShot(round(1000 * rng.uniform(args.min_s, args.max_s)), edit)
    return int(app.exec())


if __name__ == "__main__":
    sys.exit(main())
