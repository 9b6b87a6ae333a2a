#!/usr/bin/env bash
# One-time set-up of a fresh machine: Debian packages, .venv, all four packages editable.
# Called by `make setup` (and so by `make demo` / `make test`); safe to rerun.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

# Open3D needs libusb-1.0 (and libgomp); install them when missing.
need=()
ldconfig -p | grep -q 'libusb-1.0.so.0' || need+=(libusb-1.0-0)
ldconfig -p | grep -q 'libgomp.so.1' || need+=(libgomp1)
if [ ${#need[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${need[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PYTHON" -m venv .venv
fi
PIP=(.venv/bin/python -m pip --disable-pip-version-check -q)
# torch first, pinned, so nothing else pulls a CUDA build.
.venv/bin/python -c "import torch" 2>/dev/null || { "${PIP[@]}" install "torch==2.13.0" 2>&1 | grep -v "^WARNING: Location" || true; }
"${PIP[@]}" install -e packages/core -e packages/datagen -e packages/models -e packages/evaluation \
  -r requirements-dev.txt 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import grasplab_core, grasplab_datagen, grasplab_models, grasplab_evaluation, open3d, pybullet, coacd, fcl, torch" \
  || { echo "setup: the installed packages do not import; see the pip output above" >&2; exit 1; }
echo "setup: ok ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
