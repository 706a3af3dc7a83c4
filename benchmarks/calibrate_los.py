"""Calibration of the LOS half of Table 1: the grid's LOS cells at the paper's 50 episodes per cell (by hand).

Runs every LOS controller on every (boat, task, flow family) cell of the grid, with the grid's own paired
episodes (``flowmo.plan.cell.cell_episodes``), and prints, per boat and controller, success with its 95 %
Wilson interval, mean final distance, energy and steps beside the paper's entry; success per task and per
flow family; and success against the episode's flow strength (the flow's peak speed over the workspace
divided by the boat's still-water top speed), in bins. Writes it all as one long CSV (``--out``).

    .venv/bin/python benchmarks/calibrate_los.py                  # 50 episodes per cell (the paper profile's)
    .venv/bin/python benchmarks/calibrate_los.py --episodes 10    # quicker
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flowmo.config import REPO_ROOT, load
from flowmo.io import write_csv
from flowmo.names import BOATS, FLOW_FAMILIES, LABELS, LOS_METHODS, TASKS
from flowmo.plan.cell import grid_episodes
from flowmo.plan.runner import run_los
from flowmo.sim import top_speed
from flowmo.stats import wilson

#: The paper's LOS block of Table 1: success %, final distance, energy, steps, per boat.
PAPER = {
    ("pid_los", "twin"): (85.4, 0.699, 210.5, 300.6), ("noflow_los", "twin"): (51.1, 1.117, 120.0, 194.9),
    ("estimator_los", "twin"): (91.2, 0.626, 198.7, 298.5), ("oracle_los", "twin"): (50.7, 1.128, 131.2, 201.1),
    ("pid_los", "triangle"): (100.0, 0.498, 162.4, 320.8), ("noflow_los", "triangle"): (100.0, 0.499, 144.3, 289.7),
    ("estimator_los", "triangle"): (100.0, 0.505, 149.3, 286.1),
    ("oracle_los", "triangle"): (100.0, 0.513, 141.6, 288.8),
}
STRENGTH_BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, np.inf)


def flow_strength(boat, params, flows):
    """Each episode's flow strength: the flow's peak speed over the workspace over the boat's top speed."""
    return np.array([f.peak_speed() for f in flows]) / top_speed(boat, params)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=50, help="episodes per cell (the paper profile's 50)")
    ap.add_argument("--profile", action="append", default=[], help="profile merged over config/config.yaml")
    ap.add_argument("--out", default="results/calibration/los.csv", help="the long CSV for the figure")
    args = ap.parse_args()
    cfg = load([REPO_ROOT / "config/config.yaml", *args.profile])
    dt, sub = cfg["sim"]["dt"], cfg["sim"]["substeps"]
    rows, t0 = [], time.perf_counter()

    def add(boat, method, group, value, ok, extra=("", "", "")):
        lo, hi = wilson(ok.sum(), ok.size)
        rows.append([boat, method, group, value, ok.size, int(ok.sum()), f"{100 * ok.mean():.2f}",
                     f"{100 * lo:.2f}", f"{100 * hi:.2f}", *extra])

    for boat in BOATS:
        insts, params, flows, task_of, flow_of = grid_episodes(cfg, boat, TASKS, FLOW_FAMILIES, args.episodes)
        strength = flow_strength(boat, params, flows)
        print(f"\n{boat}: {len(insts)} episodes per controller; flow strength (peak flow / top speed) median "
              f"{np.median(strength):.2f}, 90th percentile {np.percentile(strength, 90):.2f}, max {strength.max():.2f}")
        print(f"  {'controller':24s} {'success % [95% CI]':>24s} {'paper':>6s}   {'dist':>6s} {'paper':>6s}   "
              f"{'energy':>7s} {'paper':>6s}   {'steps':>6s} {'paper':>6s}")
        for m in LOS_METHODS:
            res = run_los(m, [boat] * len(insts), params, flows, insts, dt, sub)
            ok = res["success"].astype(bool)
            dist = res["final_distance"].mean()
            energy = res["energy"][ok].mean() if ok.any() else np.nan
            steps = res["steps"][ok].mean() if ok.any() else np.nan
            lo, hi = wilson(ok.sum(), ok.size)
            ps, pd, pe, pt = PAPER[(m, boat)]
            print(f"  {LABELS[m]:24s} {100 * ok.mean():6.1f} [{100 * lo:5.1f}, {100 * hi:5.1f}]     {ps:6.1f}   "
                  f"{dist:6.3f} {pd:6.3f}   {energy:7.1f} {pe:6.1f}   {steps:6.1f} {pt:6.1f}")
            add(boat, m, "all", "all", ok, (f"{dist:.4f}", f"{energy:.3f}", f"{steps:.2f}"))
            for task in TASKS:
                add(boat, m, "task", task, ok[task_of == task])
            for flow in FLOW_FAMILIES:
                add(boat, m, "flow", flow, ok[flow_of == flow])
            bins = np.digitize(strength, STRENGTH_BINS[1:-1])
            for b in range(len(STRENGTH_BINS) - 1):
                if (bins == b).any():
                    add(boat, m, "strength", f"{STRENGTH_BINS[b]:.1f}-{STRENGTH_BINS[b + 1]:.1f}", ok[bins == b])
            per_task = " ".join(f"{t} {100 * ok[task_of == t].mean():.0f}" for t in TASKS)
            per_bin = " ".join(f"{STRENGTH_BINS[b]:.1f}+: {100 * ok[bins == b].mean():.0f} ({(bins == b).sum()})"
                               for b in range(len(STRENGTH_BINS) - 1) if (bins == b).any())
            print(f"    per task: {per_task}\n    per strength bin (episodes): {per_bin}")
    write_csv(REPO_ROOT / args.out if not args.out.startswith("/") else args.out,
              ("boat", "method", "group", "value", "episodes", "successes", "success_pct", "lo_pct", "hi_pct",
               "final_distance", "energy", "steps"), rows)
    print(f"\n{len(rows)} rows -> {args.out} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
