"""Calibration of the LOS half of Table 1: the grid's LOS cells at the paper's 50 episodes per cell (by hand).

Runs every LOS controller on every (boat, task, flow family) cell of the grid, with the grid's own paired
episodes (``flowmo.plan.cell.cell_episodes``), and prints, per boat and controller, success with its 95 %
Wilson interval, mean final distance, energy and steps beside the paper's entry; success per task and per
flow family; and success against the episode's flow strength (the flow's peak speed over the workspace
divided by the boat's still-water top speed), in bins. Writes it all as one long CSV (``--out``).

    .venv/bin/flowmo calibrate-los                  # 50 episodes per cell (the paper profile's)
    .venv/bin/flowmo calibrate-los --episodes 10    # quicker
    .venv/bin/flowmo calibrate-los --configfile config/config.yaml config/paper.yaml

The workflow's ``los_calibration`` rule makes the same table from the grid's own LOS cells at the run's
episodes per cell; this tool runs them at any count, outside a run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--episodes", type=int, default=50, help="episodes per cell (the paper profile's 50)")
    ap.add_argument("--configfile", nargs="+", default=["config/config.yaml"],
                    help="profiles merged in order (default config/config.yaml)")
    ap.add_argument("--out", type=Path, default=Path("results/calibration/los.csv"), help="the long CSV written")


def main(args) -> int:
    import numpy as np

    from flowmo.config import load
    from flowmo.io import write_csv
    from flowmo.names import BOATS, FLOW_FAMILIES, LABELS, LOS_METHODS, TASKS
    from flowmo.plan.calibration import CALIBRATION_COLUMNS, PAPER_LOS, calibration_rows, flow_strength
    from flowmo.plan.cell import grid_episodes
    from flowmo.plan.los import LOSSettings
    from flowmo.plan.runner import run_los

    cfg = load(args.configfile)
    dt, sub = cfg["sim"]["dt"], cfg["sim"]["substeps"]
    settings = LOSSettings.from_config(cfg["plan"]["los"])
    rows, t0 = [], time.perf_counter()

    for boat in BOATS:
        insts, params, flows, task_of, flow_of = grid_episodes(cfg, boat, TASKS, FLOW_FAMILIES, args.episodes)
        strength = flow_strength(boat, params, flows)
        print(f"\n{boat}: {len(insts)} episodes per controller; flow strength (peak flow / top speed) median "
              f"{np.median(strength):.2f}, 90th percentile {np.percentile(strength, 90):.2f}, max {strength.max():.2f}")
        print(f"  {'controller':24s} {'success % [95% CI]':>24s} {'paper':>6s}   {'dist':>6s} {'paper':>6s}   "
              f"{'energy':>7s} {'paper':>6s}   {'steps':>6s} {'paper':>6s}")
        for m in LOS_METHODS:
            res = run_los(m, [boat] * len(insts), params, flows, insts, dt, sub, settings)
            got = calibration_rows(boat, m, res["success"], res["final_distance"], res["energy"],
                                   res["steps"].astype(np.float64), task_of, flow_of, strength)
            rows += got
            head = got[0]
            ps, pd, pe, pt = PAPER_LOS[(m, boat)]
            print(f"  {LABELS[m]:24s} {float(head[6]):6.1f} [{float(head[7]):5.1f}, {float(head[8]):5.1f}]     "
                  f"{ps:6.1f}   {float(head[9]):6.3f} {pd:6.3f}   {head[10] or 'nan':>7s} {pe:6.1f}   "
                  f"{head[11] or 'nan':>6s} {pt:6.1f}")
            for group in ("task", "strength"):
                cells = " ".join(f"{r[3]} {float(r[6]):.0f} ({r[4]})" for r in got if r[2] == group)
                print(f"    per {group}: {cells}")
    write_csv(args.out, CALIBRATION_COLUMNS, rows)
    print(f"\n{len(rows)} rows -> {args.out} in {time.perf_counter() - t0:.0f} s")
    return 0
