"""Learned cells planned together against one job per cell: the jobs' wall time and whether the cells agree.

    python benchmarks/bench_cells.py --models results/models --configfile config/config.yaml \
        --cells flowmo/twin/square lewm/triangle/reach --out /tmp/cells [--baseline /tmp/old] [--threads 1]

For each (method, boat, task) of ``--cells``, in turn: one ``flowmo plan-cells-learned`` job (the cells of every
family of ``plan.flows`` planned together, as ``plan.group_flows: true`` runs them), one ``flowmo
plan-cell-learned`` job per family (as ``false`` runs them) and, with ``--baseline DIR`` (another checkout),
the same per-cell jobs with that checkout's package (``PYTHONPATH=DIR/src``). Each job is a fresh process at
``--threads`` torch threads, timed from start to exit (so ``import torch`` and loading the model count, as
they do in the workflow). The order of the ways rotates from one (method, boat, task) to the next. Every way
must give each cell the same episodes and draws (paper/PROTOCOL.md, section 21); the script says, per way,
how many cells' CSV and trajectories are byte-identical to the reference's (the baseline's, else the per-cell
jobs') and, where not, how many episodes' success or trajectory differ. Prints one JSON line per (method,
boat, task) and a total; the outputs stay under ``--out``.

With ``--rollouts`` the ways are instead the grouped jobs with each ``plan.rollout`` (``torch``, the
reference, and ``onnxruntime``), so the whole learned-cell stage's time is compared between the two, tracing
included:

    python benchmarks/bench_cells.py --rollouts --models results/models --configfile config/config.yaml \
        --cells flowmo/twin/square lewm/triangle/zigzag --out /tmp/cells
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from flowmo.config import REPO_ROOT as REPO
from flowmo.config import load
from flowmo.plan.cell import load_trajectories

sys.path.insert(0, str(Path(__file__).parent))
from baseline import rotated  # noqa: E402


def _job(args: list[str], threads: int, env=None) -> float:
    """Run ``flowmo ARGS`` in a fresh process; its wall seconds."""
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "flowmo.cli", *args, "--threads", str(threads)],
                          capture_output=True, text=True, env=env)
    if proc.returncode:
        raise SystemExit(f"flowmo {' '.join(args)} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return time.perf_counter() - t


def run_way(way: str, root: Path, ids: list[str], flows: list[str], conf: list[str], env, threads: int) -> float:
    """One (method, boat, task)'s cells the ``way`` given (``grouped`` or ``grouped_<rollout>``: one job, with
    that ``plan.rollout``; else one job per cell, with ``env``'s package for the baseline), each cell's files
    under ``root/way/<flow>/``; the jobs' seconds."""
    if way.startswith("grouped"):
        d = root / way / "job"
        d.mkdir(parents=True, exist_ok=True)
        if way != "grouped":
            rollout = root / way / "rollout.yaml"
            rollout.write_text(f"plan:\n  rollout: {way.removeprefix('grouped_')}\n")
            conf = [*conf, f"--configfile={rollout.resolve()}"]
        seconds = _job(["plan-cells-learned", *ids, f"--out=cells={d}", *conf], threads)
        for flow in flows:
            (root / way / flow).mkdir(parents=True, exist_ok=True)
            (root / way / flow / "cell.csv").write_bytes((d / f"{flow}.csv").read_bytes())
            (root / way / flow / "cell.npz").write_bytes((d / f"{flow}.trajectories.npz").read_bytes())
        return seconds
    seconds = 0.0
    for flow in flows:
        d = root / way / flow
        d.mkdir(parents=True, exist_ok=True)
        seconds += _job(["plan-cell-learned", *ids, "--flow", flow, f"--out=csv={d / 'cell.csv'}",
                         f"--out=trajectories={d / 'cell.npz'}", *conf], threads, env)
    return seconds


def compare(a: Path, b: Path) -> dict:
    """Two runs of one cell: byte equality of its files, and how many episodes differ where they are not equal."""
    same = all((a / f).read_bytes() == (b / f).read_bytes() for f in ("cell.csv", "cell.npz"))
    ta, tb = load_trajectories(a / "cell.npz"), load_trajectories(b / "cell.npz")
    poses_a, poses_b = np.nan_to_num(ta["poses"], nan=1e9), np.nan_to_num(tb["poses"], nan=1e9)
    return {"identical": same, "episodes": len(ta["steps"]),
            "success_differs": int((ta["success"] != tb["success"]).sum()),
            "trajectory_differs": int((~np.all(poses_a == poses_b, axis=(1, 2))).sum()),
            "success": int(tb["success"].sum())}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", required=True, type=Path, help="the trained models' directory (<method>.pt)")
    ap.add_argument("--configfile", action="append", required=True, help="the profile (repeatable)")
    ap.add_argument("--cells", nargs="+", required=True, metavar="METHOD/BOAT/TASK")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--baseline", type=Path, help="another checkout, whose per-cell jobs are the reference")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rollouts", action="store_true", help="compare the grouped jobs' plan.rollout backends")
    args = ap.parse_args()
    flows = list(load(args.configfile)["plan"]["flows"])
    conf = [f"--configfile={Path(c).resolve()}" for c in args.configfile]
    if args.rollouts:
        ways, reference = ["grouped_torch", "grouped_onnxruntime"], "grouped_torch"
    else:
        ways = ["grouped", "per_cell"] + (["baseline"] if args.baseline else [])
        reference = "baseline" if args.baseline else "per_cell"
    base_env, base_conf = None, conf
    if args.baseline:  # the baseline reads its own checkout's copy of each profile (its schema may differ)
        base_env = {**os.environ, "PYTHONPATH": str(args.baseline.resolve() / "src")}
        base_conf = [f"--configfile={args.baseline.resolve() / Path(c).resolve().relative_to(REPO)}"
                     for c in args.configfile]
    total = {w: {"seconds": 0.0, "identical": 0, "trajectory_differs": 0, "success_differs": 0} for w in ways}
    for k, spec in enumerate(args.cells):
        method, boat, task = spec.split("/")
        ids = ["--method", method, "--boat", boat, "--task", task]
        model = f"--in=model_file={args.models.resolve() / f'{method}.pt'}"
        root = args.out / method / boat / task

        order = rotated(ways, k)
        seconds = {way: run_way(way, root, [*ids, model], flows, base_conf if way == "baseline" else conf,
                                base_env if way == "baseline" else None, args.threads) for way in order}
        row = {"cells": spec, "reference": reference}
        for way in ways:
            got = [compare(root / reference / flow, root / way / flow) for flow in flows]
            row[way] = {"s": round(seconds[way], 2), "identical_cells": sum(c["identical"] for c in got),
                        "trajectory_differs": sum(c["trajectory_differs"] for c in got),
                        "success_differs": sum(c["success_differs"] for c in got),
                        "success": sum(c["success"] for c in got)}
            total[way]["seconds"] += seconds[way]
            for key in ("identical", "trajectory_differs", "success_differs"):
                total[way][key] += row[way]["identical_cells" if key == "identical" else key]
        row["speedup_over_reference"] = {w: round(seconds[reference] / seconds[w], 3) for w in ways}
        print(json.dumps(row), flush=True)
    for way in ways:
        total[way]["speedup_over_reference"] = round(total[reference]["seconds"] / total[way]["seconds"], 3)
        total[way]["seconds"] = round(total[way]["seconds"], 1)
    print(json.dumps({"total": total, "cells": len(flows) * len(args.cells),
                      "episodes_per_cell": int(load(args.configfile)["plan"]["episodes"])}), flush=True)


if __name__ == "__main__":
    main()
