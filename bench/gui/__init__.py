"""The GUI benchmark (``python -m bench.gui.bench_gui``): the one bench package that may import ``graphseam_gui``."""
