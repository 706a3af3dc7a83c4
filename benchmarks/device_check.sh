#!/usr/bin/env bash
# The device check of the paper profile (PROTOCOL section 19): one script, at most 8 minutes on one H100, one JSON
# summary (default: $OUT/device_check.json, else results/device_check.json). See device_check.py for its
# steps. It needs only Python 3.11+ with PyTorch, numpy, PyYAML, scikit-learn and tqdm, as a GPU machine's
# stock image has them (no network, no snakemake, no install: the package is read from src/).
#
#   bash benchmarks/device_check.sh                 # on the GPU
#   bash benchmarks/device_check.sh --cpu --tiny    # a check of the script on CPU (about a minute; in the suite)
#
# PYTHON names the interpreter (default: python3).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
export PYTHONPATH="$root/src${PYTHONPATH:+:$PYTHONPATH}"
export PYTHONUNBUFFERED=1
exec "${PYTHON:-python3}" "$root/benchmarks/device_check.py" "$@"
