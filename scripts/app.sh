#!/usr/bin/env bash
# Installs GraphSeam, then opens the app on its built-in demo. Without a display (a bare server), it renders
# the window once under Xvfb to graphseam-demo.png instead.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
PY=${PYTHON:-python3}
if [ -n "${DISPLAY:-}" ]; then
  exec $PY main.py "$@"
else
  echo "no DISPLAY: rendering the app window under Xvfb to graphseam-demo.png"
  exec xvfb-run -a -s "-screen 0 1600x1000x24" $PY main.py --screenshot graphseam-demo.png "$@"
fi
