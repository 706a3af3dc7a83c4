#!/usr/bin/env bash
# Set up the FlowMo-WM artifact: a virtualenv in .venv with the pinned environment
# (environment.lock) and the flowmo package installed in editable mode.
# Idempotent: a second run with an unchanged environment.lock installs nothing.
#   bash install.sh                     # finds a Python >= 3.11 (python3.11, python3.12, python3.13, python3)
#   PYTHON=/path/to/python bash install.sh
#   bash install.sh --which-python      # only say which Python it would use
set -euo pipefail
cd "$(dirname "$0")"

# The first of these that is Python 3.11 or newer (or $PYTHON, which must be).
find_python() {
  local candidates=(python3.11 python3.12 python3.13 python3)
  if [ -n "${PYTHON:-}" ]; then candidates=("$PYTHON"); fi
  local py
  for py in "${candidates[@]}"; do
    if command -v "$py" >/dev/null 2>&1 &&
      "$py" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' >/dev/null 2>&1; then
      command -v "$py"
      return 0
    fi
  done
  echo "install.sh: no Python 3.11 or newer found (tried: ${candidates[*]});" \
    "install one, or name it with PYTHON=/path/to/python bash install.sh" >&2
  return 1
}

PY=$(find_python)
if [ "${1:-}" = "--which-python" ]; then
  echo "$PY"
  exit 0
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.flowmo-installed
want=$(sha256sum environment.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -r environment.lock
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
  echo "$want" > "$stamp"
fi
