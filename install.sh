#!/usr/bin/env bash
# Set up the FlowMo-WM artifact: a virtualenv in .venv with the pinned environment
# (environment.lock) and the flowmo package installed in editable mode.
# Idempotent: a second run with an unchanged environment.lock installs nothing.
#   PYTHON=python3.11 bash install.sh
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-python3.11}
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
