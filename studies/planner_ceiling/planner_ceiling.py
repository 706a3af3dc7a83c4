"""The planner's ceiling: the shared planner with the true simulator as its model, at a given budget (by hand).

A perfect world model can do no better than this with the same planner and budget, so it bounds every
learned planner's success. Runs the grid's own paired episodes (the first ``--episodes`` of each
(boat, task, flow family) cell) and prints success per boat and task with 95 % Wilson intervals.

    .venv/bin/python studies/planner_ceiling/planner_ceiling.py          # the default profile's budget
    .venv/bin/python studies/planner_ceiling/planner_ceiling.py --candidates 128 --horizon 30 --iterations 3 \\
        --replan-every 5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from flowmo.names import BOATS, FLOW_FAMILIES, TASKS
from flowmo.plan.cell import grid_episodes, planner_settings
from flowmo.plan.oracle import run_oracle_planned
from flowmo.seeding import rng_for
from flowmo.stats import wilson

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    profile_option(ap)
    ap.add_argument("--episodes", type=int, default=1, help="episodes per (boat, task, flow family) cell")
    ap.add_argument("--boats", nargs="+", default=list(BOATS))
    ap.add_argument("--flows", nargs="+", default=list(FLOW_FAMILIES))
    for key in ("candidates", "horizon", "iterations", "elites", "replan_every"):
        ap.add_argument(f"--{key.replace('_', '-')}", type=int, help=f"plan.planner.{key} (default: the profile's)")
    args = ap.parse_args()
    cfg = load_profiles(args.profile)
    budget = {k: getattr(args, k) for k in ("candidates", "horizon", "iterations", "elites", "replan_every")
              if getattr(args, k) is not None}
    settings, replan_every = planner_settings({**cfg["plan"]["planner"], **budget})
    dt, sub = cfg["sim"]["dt"], cfg["sim"]["substeps"]
    print(f"planner {settings}, replanning every {replan_every} steps; {args.episodes} episode(s) per cell")
    for boat in args.boats:
        t0 = time.perf_counter()
        insts, params, flows, task_of, _ = grid_episodes(cfg, boat, TASKS, args.flows, args.episodes)
        n = len(insts)
        ok = run_oracle_planned(boat, insts, params, flows, settings, replan_every,
                                rng_for(cfg["seed"], "planner-ceiling", boat), dt, sub)["success"]
        lo, hi = wilson(ok.sum(), n)
        print(f"{boat}: {100 * ok.mean():5.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] of {n} episodes "
              f"({time.perf_counter() - t0:.0f} s)")
        for task in TASKS:
            sel = ok[task_of == task]
            lo, hi = wilson(sel.sum(), sel.size)
            print(f"  {task:16s} {100 * sel.mean():5.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] of {sel.size}")


if __name__ == "__main__":
    main()
