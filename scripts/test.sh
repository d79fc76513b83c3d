#!/usr/bin/env bash
# Installs GraphSeam with its test extras, then runs the whole test suite (GUI tests under Xvfb via pytest-xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
PY=${PYTHON:-python3}
export VTK_DEFAULT_OPENGL_WINDOW=${VTK_DEFAULT_OPENGL_WINDOW:-}
exec $PY -m pytest -q -p no:cacheprovider "$@"
