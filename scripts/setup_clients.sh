#!/usr/bin/env bash
# The PyPI clients the test suite checks OmniDist's files with, in a virtual
# environment of their own (.venv-clients): ONNX Runtime runs the exported
# ONNX files, TensorBoard's reader loads the event files. The project does not
# use them at run time. Idempotent: a second run installs nothing.
#   OMNIDIST_CLIENTS_VENV=.venv-clients   where the environment goes
#   OMNIDIST_SKIP_CLIENTS=1               skip (their tests then say they skip)
set -euo pipefail
cd "$(dirname "$0")/.."
[[ "${OMNIDIST_SKIP_CLIENTS:-0}" == "1" ]] && { echo "[clients] skipped (OMNIDIST_SKIP_CLIENTS=1)"; exit 0; }
VENV="${OMNIDIST_CLIENTS_VENV:-.venv-clients}"
# Pinned: the versions the checks were written against (docs/deploy.md).
PINS=(onnxruntime==1.23.2 tensorboard==2.20.0 numpy==2.2.6)
if [[ -x "$VENV/bin/python" ]] && "$VENV/bin/python" - "${PINS[@]}" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
try:
    sys.exit(0 if all(version(p.split("==")[0]) == p.split("==")[1] for p in sys.argv[1:]) else 1)
except PackageNotFoundError:
    sys.exit(1)
PY
then
  echo "[clients] $VENV: ${PINS[*]} present"
  exit 0
fi
PY=python3
if ! "$PY" -m venv --help >/dev/null 2>&1; then
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3-venv
fi
"$PY" -m venv "$VENV"
"$VENV/bin/pip" install -q --disable-pip-version-check "${PINS[@]}"
echo "[clients] $VENV: ${PINS[*]}"
