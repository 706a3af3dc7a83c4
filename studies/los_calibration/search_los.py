"""A grid search of the LOS controllers' unstated details against the paper's LOS block (by hand).

For one boat, every point of a grid over ``plan.los``'s settings for that boat (its cruise command,
slow-down radius and turn limit; the triangle's cross-track sway gain and damping) runs the three honest LOS
controllers (PID/LOS, No-Flow LOS, Current-Estimator LOS; Oracle-Flow LOS is left out, as PROTOCOL 15 says) on
the grid's own paired episodes of every (task, flow family) cell, and scores the point by the rule written in
``paper/PROTOCOL.md`` section 15 before the search:

* the objective: the sum, over the three controllers and their final distance, energy and steps, of the
  squared relative error against Table 1 (``objective``);
* feasible: every controller's success within 5 points of the paper's (twin), or at least 98 % (triangle)
  (``feasible``).

Points are printed best first (feasible ones before the others), with each entry against the paper's, and
written as one CSV row per (point, controller). Each point is an independent job (``--jobs`` processes, one
numpy thread each). The best points are then confirmed at the paper's 50 episodes per cell with
``flowmo calibrate-los``.

    .venv/bin/python studies/los_calibration/search_los.py --boat triangle --episodes 10 \\
        --grid cruise=0.6,0.8,1.0 slow_radius=1.5,4 cross_track_sway=0,1,2 cross_track_damping=0,1
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from flowmo.config import REPO_ROOT
from flowmo.io import write_csv
from flowmo.names import FLOW_FAMILIES, LABELS, TASKS
from flowmo.paper.values import TABLE1, TABLE1_QUANTITIES
from flowmo.plan.calibration import LOS_SEARCH_METHODS, LOS_SEARCH_OBJECTIVE
from flowmo.plan.cell import grid_episodes
from flowmo.plan.los import LOSSettings
from flowmo.plan.runner import run_los
from flowmo.stats import wilson

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option

HONEST = LOS_SEARCH_METHODS  # the entries it fits, named once in the package (the claims mark them "fitted")
#: The objective's columns of a Table 1 entry (success %, distance, energy, steps)
OBJECTIVE = tuple(i for i, (q, _) in enumerate(TABLE1_QUANTITIES) if q in LOS_SEARCH_OBJECTIVE)
PER_BOAT = ("cruise", "slow_radius", "turn_limit")  # settings with a value per boat
TRIANGLE_ONLY = ("cross_track_sway", "cross_track_damping")
COLUMNS = ("boat", "episodes", *PER_BOAT, *TRIANGLE_ONLY, "method", "success_pct", "lo_pct", "hi_pct",
           "final_distance", "energy", "steps", "paper_success_pct", "paper_final_distance", "paper_energy",
           "paper_steps", "objective", "feasible")


def feasible(boat: str, method: str, success_pct: float) -> bool:
    """PROTOCOL 15's constraint on one controller's success."""
    paper = TABLE1[(method, boat)][0]
    return success_pct >= 98.0 if boat == "triangle" else abs(success_pct - paper) <= 5.0


def objective(boat: str, entries: dict) -> float:
    """PROTOCOL 15's objective: the summed squared relative error of distance, energy and steps over the
    honest controllers; ``entries``: method -> (success %, distance, energy, steps)."""
    return float(sum(((entries[m][q] - TABLE1[(m, boat)][q]) / TABLE1[(m, boat)][q]) ** 2
                     for m in HONEST for q in OBJECTIVE))


def settings_at(base: dict, boat: str, point: dict) -> LOSSettings:
    """``plan.los`` (``base``) with the point's values for ``boat``."""
    section = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in point.items():
        if key in PER_BOAT:
            section[key][boat] = value
        else:
            section[key] = value
    return LOSSettings.from_config(section)


def evaluate(args) -> tuple[dict, dict]:
    """One point: method -> (success %, Wilson lo, hi, distance, energy, steps)."""
    cfg, boat, episodes, point = args
    dt, sub = cfg["sim"]["dt"], cfg["sim"]["substeps"]
    insts, params, flows, _, _ = grid_episodes(cfg, boat, TASKS, FLOW_FAMILIES, episodes)
    settings = settings_at(cfg["plan"]["los"], boat, point)
    out = {}
    for m in HONEST:
        res = run_los(m, [boat] * len(insts), params, flows, insts, dt, sub, settings)
        ok = res["success"].astype(bool)
        lo, hi = wilson(int(ok.sum()), ok.size)
        out[m] = (100 * ok.mean(), 100 * lo, 100 * hi, float(res["final_distance"].mean()),
                  float(res["energy"][ok].mean()) if ok.any() else np.nan,
                  float(res["steps"][ok].mean()) if ok.any() else np.nan)
    return point, out


def parse_grid(words, boat) -> list[dict]:
    axes = {}
    for w in words:
        key, _, values = w.partition("=")
        if key not in (*PER_BOAT, *TRIANGLE_ONLY) or not values:
            raise SystemExit(f"search_los: --grid takes KEY=v1,v2,... with KEY one of {PER_BOAT + TRIANGLE_ONLY}")
        if key in TRIANGLE_ONLY and boat != "triangle":
            raise SystemExit(f"search_los: {key} is the triangle's alone")
        axes[key] = [float(v) for v in values.split(",")]
    return [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())] or [{}]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boat", required=True, choices=("twin", "triangle"))
    ap.add_argument("--episodes", type=int, default=10, help="episodes per cell (the paper profile's: 50)")
    ap.add_argument("--grid", nargs="*", default=[], help="KEY=v1,v2,...: the grid's axes (default: the config)")
    profile_option(ap)
    ap.add_argument("--jobs", type=int, default=2, help="points run at once, one process each")
    ap.add_argument("--out", default="results/calibration/search_los.csv")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cfg = load_profiles(args.profile)
    points = parse_grid(args.grid, args.boat)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(evaluate, [(cfg, args.boat, args.episodes, p) for p in points]))
    scored = []
    for point, out in results:
        entries = {m: (v[0], v[3], v[4], v[5]) for m, v in out.items()}
        ok = all(feasible(args.boat, m, v[0]) for m, v in out.items())
        scored.append((not ok, objective(args.boat, entries), point, out))
    scored.sort(key=lambda s: (s[0], s[1]))
    rows = []
    print(f"{args.boat}, {args.episodes} episodes per cell, {len(points)} points in {time.perf_counter() - t0:.0f} s;"
          " entries: ours (paper)")
    for infeasible, obj, point, out in scored:
        full = settings_at(cfg["plan"]["los"], args.boat, point)
        desc = ", ".join(f"{k} {v:g}" for k, v in point.items())
        print(f"\n{'  ' if not infeasible else 'x '}{desc or 'the config'}: objective {obj:.4f}"
              f"{' (infeasible)' if infeasible else ''}")
        for m, v in out.items():
            p = TABLE1[(m, args.boat)]
            print(f"    {LABELS[m]:24s} success {v[0]:5.1f} [{v[1]:5.1f}, {v[2]:5.1f}] ({p[0]:5.1f})  dist "
                  f"{v[3]:.3f} ({p[1]:.3f})  energy {v[4]:6.1f} ({p[2]:6.1f})  steps {v[5]:6.1f} ({p[3]:6.1f})")
            rows.append([args.boat, args.episodes, full.cruise[args.boat], full.slow_radius[args.boat],
                         full.turn_limit[args.boat], full.cross_track_sway, full.cross_track_damping, m,
                         *(f"{x:.3f}" for x in v), *p,
                         f"{obj:.5f}", int(not infeasible)])
    out = REPO_ROOT / args.out if not os.path.isabs(args.out) else args.out
    write_csv(out, COLUMNS, rows)
    print(f"\n{len(rows)} rows -> {args.out}")


if __name__ == "__main__":
    main()
