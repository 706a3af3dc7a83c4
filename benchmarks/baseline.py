"""What the speed benchmarks share: the fastest-of timing, this machine's own fp32 matmul rate, and timing against
another checkout with the sides' order rotated.

A speed is only comparable within one run on one machine (sessions' machines differ by up to 1.5x, and one
machine's speed drifts between runs), so the benchmarks report:

- GFLOP/s beside ``matmul_gflops``, a 2048 x 2048 fp32 matrix product's rate measured in the same process at
  the same thread count: the share of what this CPU can do;
- with ``--baseline DIR`` (another checkout of the project, for example ``git worktree add /tmp/old
  d5e19d4``), a speedup measured in one run: ``interleaved`` runs the benchmark's measurement in a fresh
  process for this checkout and for ``DIR`` in turn, A, B, then B, A, ... (``rotated``), and keeps each side's
  minimum. The
  measuring code is this checkout's script; only the ``flowmo`` package it imports is the baseline's
  (``PYTHONPATH=DIR/src``), so both sides are timed the same way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: The flag that makes a benchmark script print one measurement as JSON on its last line (``interleaved``).
CHILD = "--measure-json"


def best_of(fn, repeats: int, warmup: bool = True) -> float:
    """The least disturbed wall time of ``fn()``: the minimum over ``repeats`` calls (after one untimed call, with
    ``warmup``)."""
    if warmup:
        fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def rotated(items: list, k: int) -> list:
    """``items`` rotated by ``k``: round ``k``'s order of the sides measured, so that no side always goes first."""
    k %= max(1, len(items))
    return list(items[k:]) + list(items[:k])


def matmul_gflops(n: int = 2048, repeats: int = 5) -> float:
    """This process's fp32 matrix-product rate at its torch thread count: 2 n^3 FLOPs over the fastest of
    ``repeats`` products (after one warm-up)."""
    import torch

    a, b = torch.randn(n, n), torch.randn(n, n)
    return 2 * n ** 3 / best_of(lambda: a @ b, repeats) / 1e9


def checkout_src(path) -> Path:
    src = Path(path).resolve() / "src"
    if not (src / "flowmo" / "__init__.py").is_file():
        raise SystemExit(f"--baseline {path}: not a checkout of this project (no src/flowmo/__init__.py there)")
    return src


def interleaved(script: str, argv: list[str], baseline, rounds: int) -> dict[str, list[dict]]:
    """``rounds`` measurements of ``script`` (this checkout's benchmark) with ``argv``, alternately importing
    this checkout's package and ``baseline``'s, each in a fresh process, one at a time (never two torch
    processes side by side). Returns each side's measurements in order: ``{"this": [...], "baseline": [...]}``."""
    sides = {"this": REPO / "src", "baseline": checkout_src(baseline)}
    out = {side: [] for side in sides}
    for r in range(rounds):
        for side in rotated(list(sides), r):
            src = sides[side]
            env = dict(os.environ, PYTHONPATH=str(src))
            proc = subprocess.run([sys.executable, script, *argv, CHILD], env=env, capture_output=True, text=True)
            if proc.returncode != 0:
                raise SystemExit(f"{script} on the {side} checkout ({src.parent}) failed:\n{proc.stderr[-3000:]}")
            out[side].append(json.loads(proc.stdout.strip().splitlines()[-1]))
            print(f"round {r + 1}/{rounds}, {side}: done", file=sys.stderr, flush=True)
    return out


def without_baseline_args(argv: list[str]) -> list[str]:
    """A benchmark's command line less ``--baseline`` and ``--rounds`` (and their values): the child's."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in ("--baseline", "--rounds"):
            skip = True
        elif not a.startswith(("--baseline=", "--rounds=")):
            out.append(a)
    return out


def fastest(runs: list[dict], key: str) -> float:
    """The minimum of ``key`` over runs: the least disturbed measurement of each side."""
    return min(float(run[key]) for run in runs)
