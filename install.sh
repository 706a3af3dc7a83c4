#!/usr/bin/env bash
# Set up the FlowMo-WM artifact: a virtualenv in .venv with the pinned environment
# (environment.lock) and the flowmo package installed in editable mode.
# Idempotent: a second run with an unchanged environment.lock installs nothing.
#   bash install.sh                     # finds a Python >= 3.11 (python3.11, python3.12, python3.13, python3)
#   PYTHON=/path/to/python bash install.sh
#   bash install.sh --which-python      # only say which Python it would use
#   bash install.sh --paper             # also the TeX Live packages that build paper/flowmo-wm.pdf (Debian's,
#                                       # with apt as root; elsewhere it names them and stops)
set -euo pipefail
cd "$(dirname "$0")"

# Debian's TeX Live packages the paper's PDF needs (latexmk, pdflatex, bibtex, natbib, booktabs), and
# poppler-utils, whose pdftotext and pdfinfo the paper's test reads the PDF with.
PAPER_PACKAGES=(latexmk texlive-latex-recommended texlive-latex-extra texlive-fonts-recommended poppler-utils)

install_paper_tools() {
  if command -v latexmk >/dev/null 2>&1 && command -v pdftotext >/dev/null 2>&1; then
    return 0
  fi
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${PAPER_PACKAGES[@]}"
  else
    echo "install.sh --paper: installing TeX Live needs apt as root; install these packages (Debian and" \
      "Ubuntu names) or their equivalents, then run it again: ${PAPER_PACKAGES[*]}" >&2
    return 1
  fi
}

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
if [ "${1:-}" = "--paper" ]; then
  install_paper_tools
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
