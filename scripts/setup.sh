#!/usr/bin/env bash
# Creates the project-local Python 3.11 venv (.venv) with the pinned torch, numpy, pybullet and
# pytest of requirements.lock, and installs the ravens_sim package into it. Cargo then builds
# against .venv's libtorch (see .cargo/config.toml). Re-running it when nothing changed takes
# well under a second: a stamp records the hash of the inputs.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=.venv
STAMP="$VENV/.tptf-setup-stamp"
PYTHON=${TPTF_PYTHON:-python3.11}

die() { echo "setup: $*" >&2; exit 1; }

command -v cargo >/dev/null 2>&1 || die "cargo not found: install a Rust toolchain (https://rustup.rs)."

inputs_hash() {
  cat requirements.lock ravens_bridge/python/pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1
}

want=$(inputs_hash)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] && [ -x "$VENV/bin/python" ]; then
  exit 0
fi

if [ ! -x "$VENV/bin/python" ]; then
  command -v "$PYTHON" >/dev/null 2>&1 \
    || die "$PYTHON not found. tptf needs CPython 3.11 with pip and venv (Debian/Ubuntu: apt-get install python3.11 python3.11-venv; or pyenv install 3.11). Set TPTF_PYTHON to use another interpreter path."
  "$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
    || die "$PYTHON is $("$PYTHON" -V 2>&1), but torch 2.11.0/pybullet 3.2.7 wheels are pinned for Python 3.11."
  "$PYTHON" -m venv --help >/dev/null 2>&1 || die "$PYTHON has no venv module (apt-get install python3.11-venv)."
  echo "setup: creating $VENV with $("$PYTHON" -V 2>&1)"
  "$PYTHON" -m venv "$VENV" || die "could not create $VENV (is python3.11-venv / ensurepip installed?)"
fi
"$VENV/bin/python" -m pip --version >/dev/null 2>&1 || die "$VENV has no pip (apt-get install python3.11-venv, then remove $VENV and retry)."

echo "setup: installing requirements.lock into $VENV (torch is large; the first run takes minutes)"
"$VENV/bin/python" -m pip install --quiet -r requirements.lock
"$VENV/bin/python" -m pip install --quiet --no-deps -e ravens_bridge/python
"$VENV/bin/python" -c 'import torch, pybullet, numpy, ravens_sim' \
  || die "the venv does not import torch/pybullet/numpy/ravens_sim after installation"
echo "$want" > "$STAMP"
echo "setup: done ($("$VENV/bin/python" -c 'import torch; print("torch", torch.__version__)'))"
