#!/usr/bin/env bash
# Set up the FlowMo-WM artifact: a virtualenv in .venv with the pinned environment
# (environment.lock) and the flowmo package installed in editable mode.
# Idempotent: a second run with an unchanged environment.lock installs nothing.
#   bash install.sh                     # finds a Python >= 3.11 (python3.11, python3.12, python3.13, python3)
#   PYTHON=/path/to/python bash install.sh
#   bash install.sh --which-python      # only say which Python it would use
#   bash install.sh --paper             # also the TeX Live packages that build paper/flowmo-wm.pdf (Debian's,
#                                       # with apt as root; elsewhere it names them and stops)
#   bash install.sh --gpu               # a GPU workstation: torch 2.13.0's CUDA build from the public registry
#   bash install.sh --cpu               # torch 2.13.0's CPU build (about 190 MB) from PyTorch's CPU index
#                                       # ($TORCH_CPU_INDEX), in place of the CUDA build (about 2.7 GB)
# The options combine. Every install ends by saying which torch build it has and whether torch sees a GPU.
#
# Which torch: environment.lock pins torch==2.13.0. On the public registry, for Linux x86-64, that pin is the
# CUDA 13 build (a 527 MB wheel) and pulls about 2.2 GB of NVIDIA and triton wheels the lock does not pin
# (cuBLAS, cuDNN, NCCL, cuFFT, cuSPARSE, ...): it runs on a CPU too. A registry that offers the CPU build under
# the same pin (2.13.0+cpu) gives that one. The default and test profiles need only the CPU build; the paper
# profile on a GPU needs the CUDA build (--gpu), and its runs stop at their first torch job without a CUDA device.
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

WHICH_PYTHON=0 PAPER=0 GPU=0 CPU=0
for arg in "$@"; do
  case "$arg" in
    --which-python) WHICH_PYTHON=1 ;;
    --paper) PAPER=1 ;;
    --gpu) GPU=1 ;;
    --cpu) CPU=1 ;;
    *) echo "install.sh: unknown option $arg (it takes --which-python, --paper, --gpu, --cpu)" >&2; exit 2 ;;
  esac
done
if [ "$GPU" = 1 ] && [ "$CPU" = 1 ]; then
  echo "install.sh: --gpu and --cpu ask for two torch builds; give one" >&2
  exit 2
fi
PY=$(find_python)
if [ "$WHICH_PYTHON" = 1 ]; then
  echo "$PY"
  exit 0
fi
if [ "$PAPER" = 1 ]; then
  install_paper_tools
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
TORCH_VERSION=$(sed -n 's/^torch==//p' environment.lock)
PIP=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
installed_torch() { .venv/bin/python -c 'import importlib.metadata as m; print(m.version("torch"))' 2>/dev/null || true; }
if [ "$CPU" = 1 ] && [ "$(installed_torch)" != "$TORCH_VERSION+cpu" ]; then
  # before the lock, so that its torch==2.13.0 finds the CPU build in place and fetches no CUDA build
  "${PIP[@]}" "torch==$TORCH_VERSION+cpu" --index-url "${TORCH_CPU_INDEX:-https://download.pytorch.org/whl/cpu}"
fi
stamp=.venv/.flowmo-installed
want=$(sha256sum environment.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  "${PIP[@]}" -r environment.lock
  "${PIP[@]}" --no-deps -e .
  echo "$want" > "$stamp"
fi
if [ "$GPU" = 1 ]; then
  # `===` is the exact version string: the public build (CUDA), never a local variant such as 2.13.0+cpu
  "${PIP[@]}" "torch===$TORCH_VERSION"
fi
.venv/bin/python -c 'import torch
build = "CUDA " + torch.version.cuda + " build" if torch.version.cuda else "CPU build"
gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
print(f"install.sh: torch {torch.__version__} ({build});", f"sees GPU 0: {gpu}" if gpu else "sees no GPU")'
