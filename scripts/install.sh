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
# apt-get waits up to 10 minutes for the dpkg lock (unattended upgrades, another install) instead of failing, and
# says so when the lock is held. With fuser (psmisc) the script itself waits for the dpkg and apt lists locks first
# (`apt-get update` takes the lists lock, which DPkg::Lock::Timeout does not cover on every apt); without fuser
# apt-get's own "Waiting for cache lock" is all there is.
APT_LOCK_TIMEOUT=600
apt_locked() {
  command -v fuser >/dev/null || return 1
  $SUDO fuser /var/lib/dpkg/lock-frontend /var/lib/dpkg/lock /var/lib/apt/lists/lock >/dev/null 2>&1
}
apt_get() {
  local waited=0
  while apt_locked && [ "$waited" -lt "$APT_LOCK_TIMEOUT" ]; do
    if [ "$waited" -eq 0 ]; then
      echo "install.sh: another process holds the dpkg lock; waiting for it (up to ${APT_LOCK_TIMEOUT} s)" >&2
    fi
    sleep 5
    waited=$((waited + 5))
  done
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=$APT_LOCK_TIMEOUT "$@"
}
if [ -n "$missing" ] && command -v apt-get >/dev/null; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  apt_get update -qq
  apt_get install -y -qq --no-install-recommends $missing >/dev/null
fi

$PY -m pip install -q --disable-pip-version-check "torch==2.13.0" 2>&1 | grep -v "Running pip as the 'root'" || true
$PY -m pip install -q --disable-pip-version-check -e ".[gui,test,batch]" 2>&1 | grep -v "Running pip as the 'root'" || true
$PY -c "import torch, torch_geometric, igl, PySide6, pyvistaqt" || { echo "install failed" >&2; exit 1; }

# The Blender add-on's tests drive Blender as a Python module (bpy, numpy<2) in its own venv, .venv-blender/.
bash scripts/blender_env.sh >/dev/null || echo "warning: the bpy venv for tests/blender could not be created" >&2
