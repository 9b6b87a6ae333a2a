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
# The roots (torch 2.13.0, the four packages editable, the development tools: scripts/lock.py --roots), in one
# resolution constrained by requirements.lock, so every machine gets the same versions and torch the CPU wheel.
# `make lock` runs this with GRASPLAB_LOCK= (no lock: pip keeps what is installed where it satisfies, UPGRADE=1
# takes the newest allowed) and then pins the result.
LOCK=${GRASPLAB_LOCK-requirements.lock}
mapfile -t ROOTS < <("$PYTHON" scripts/lock.py --roots)
args=()
[ -n "$LOCK" ] && args+=(-c "$LOCK")
[ -n "${UPGRADE:-}" ] && args+=(--upgrade --upgrade-strategy eager)
"${PIP[@]}" install "${args[@]}" "${ROOTS[@]}" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import grasplab_core, grasplab_datagen, grasplab_models, grasplab_evaluation, open3d, pybullet, coacd, fcl, torch" \
  || { echo "setup: the installed packages do not import; see the pip output above" >&2; exit 1; }
echo "setup: ok ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
