"""GraphSeam's benchmarks and paper experiments: run each as ``python -m bench.NAME`` from the repository root.

bench/README.md maps every script to the tables it writes in bench/results/, the docs section that quotes them and
how long it runs. ``bench.common`` holds what the scripts share (paths, the machine line, timing, the results
writer); the GUI benchmark, the only module that may import ``graphseam_gui``, is in ``bench.gui``.
"""
