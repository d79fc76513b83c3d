#!/usr/bin/env bash
# Creates the Blender-as-a-module venv the add-on's tests drive (tests/blender): the `bpy` pip package with the
# numpy<2 it needs, in its own venv because the project's own environment has numpy 2. Idempotent: a venv that
# already imports bpy is left as it is. Prints the venv's python on the last line.
#   bash scripts/blender_env.sh [VENV_DIR]      (default .venv-blender, git-ignored)
# bpy 4.2 is built for CPython 3.11: BLENDER_PYTHON names the interpreter to build the venv from.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${1:-${GRAPHSEAM_BLENDER_VENV:-.venv-blender}}
BASE=${BLENDER_PYTHON:-python3.11}
command -v "$BASE" >/dev/null || BASE=python3
BPY_SPEC=${BPY_SPEC:-bpy==4.2.*}

if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c "import bpy" >/dev/null 2>&1; then
  echo "$VENV/bin/python"
  exit 0
fi
version=$("$BASE" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
if [ "$version" != "3.11" ]; then
  echo "blender_env: $BPY_SPEC needs Python 3.11, $BASE is $version (set BLENDER_PYTHON)" >&2
  exit 1
fi
rm -rf "$VENV"
"$BASE" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "$BPY_SPEC" "numpy<2" 2>&1 \
  | grep -v -e "Running pip as the .root." -e "^WARNING: Location" || true
"$VENV/bin/python" -c "import bpy" >/dev/null 2>&1 || { echo "blender_env: installing $BPY_SPEC failed" >&2; exit 1; }
echo "$VENV/bin/python"
