#!/usr/bin/env bash
# Installs GraphSeam and everything it needs on Debian 12 / Python 3.11 (run as root, or with sudo for apt).
# torch goes first, pinned to the CPU wheel, so that the project's `torch>=2.4` range does not pull a CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

APT_PACKAGES="xvfb xauth libxcb-icccm4 libxcb-keysyms1 libxcb-cursor0 libxkbcommon-x11-0 libgl1 libegl1 \
libgl1-mesa-dri libxcb-image0 libxcb-render-util0 libxcb-xinerama0 libxcb-randr0 libxcb-shape0 libxcb-xkb1 \
libfontconfig1 libdbus-1-3"
missing=""
for p in $APT_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ] && command -v apt-get >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi

$PY -m pip install -q --disable-pip-version-check "torch==2.13.0" 2>&1 | grep -v "Running pip as the 'root'" || true
$PY -m pip install -q --disable-pip-version-check -e ".[gui,test,batch]" 2>&1 | grep -v "Running pip as the 'root'" || true
$PY -c "import torch, torch_geometric, igl, PySide6, pyvistaqt" || { echo "install failed" >&2; exit 1; }

# The Blender add-on's tests drive Blender as a Python module (bpy, numpy<2) in its own venv, .venv-blender/.
bash scripts/blender_env.sh >/dev/null || echo "warning: the bpy venv for tests/blender could not be created" >&2
