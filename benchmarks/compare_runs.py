"""Two workflow runs side by side (by hand): prediction, planning and claim verdicts, with intervals.

For a change whose effect is the question (a recipe, a render setting), run the workflow before and after
into two ``results/`` folders and compare:

* each model's pos@h and heading@h [m, rad] with the evaluation's bootstrap intervals (``eval/prediction.csv``),
  at h = 1, 20 and 60;
* each planning method's success per boat with 95 % Wilson intervals (``plan/episodes.csv``), the learned
  planners' per task, and, in the second run, the exact McNemar test of each learned method against FlowMo-WM
  on the same episodes;
* every claim whose verdict differs (``claims.csv``), and the two runs' claims lines.

    .venv/bin/python benchmarks/compare_runs.py BEFORE/results AFTER/results [--horizons 1 20 60]
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from flowmo.names import BOATS, MODELS, TASKS
from flowmo.stats import mcnemar, wilson


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def prediction(results: Path) -> dict:
    """(model, h, metric) -> (mean, lo, hi)."""
    return {(r["model"], int(r["h"]), r["metric"]): (float(r["mean"]), float(r["lo"]), float(r["hi"]))
            for r in rows(results / "eval" / "prediction.csv")}


def successes(results: Path) -> dict:
    """(method, boat) -> {(task, flow, episode): success}."""
    out = defaultdict(dict)
    for r in rows(results / "plan" / "episodes.csv"):
        out[r["method"], r["boat"]][r["task"], r["flow"], int(r["episode"])] = r["success"] == "1"
    return out


def rate(ok: dict) -> str:
    k, n = sum(ok.values()), len(ok)
    lo, hi = wilson(k, n)
    return f"{100 * k / n:5.1f} [{100 * lo:.1f}, {100 * hi:.1f}] ({k}/{n})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--horizons", type=int, nargs="+", default=[1, 20, 60])
    args = ap.parse_args()
    runs = {"before": args.before, "after": args.after}

    pred = {k: prediction(p) for k, p in runs.items()}
    print("prediction: mean [95 % interval], before -> after")
    for m in MODELS:
        for metric, unit in (("position", "m"), ("heading", "rad")):
            for h in args.horizons:
                b, a = (pred[k].get((m, h, metric)) for k in runs)
                if b and a:
                    print(f"  {m:7s} {metric}@{h:<3d} [{unit}]: {b[0]:.3f} [{b[1]:.3f}, {b[2]:.3f}] -> "
                          f"{a[0]:.3f} [{a[1]:.3f}, {a[2]:.3f}]")

    succ = {k: successes(p) for k, p in runs.items()}
    methods = sorted({m for m, _ in succ["after"]}, key=lambda m: (m not in MODELS, m))
    print("\nplanning success % [95 % Wilson] (successes/episodes), before -> after")
    for m in methods:
        for boat in BOATS:
            b, a = succ["before"].get((m, boat)), succ["after"].get((m, boat))
            if a:
                print(f"  {m:14s} {boat:8s}: {rate(b) if b else '-':28s} -> {rate(a)}")
    print("\nlearned planners' successes per task (reach, station keeping, square, zigzag), before -> after")
    for m in MODELS:
        for boat in BOATS:
            per = [" ".join(f"{sum(v for (t, _, _), v in succ[k].get((m, boat), {}).items() if t == task)}"
                            f"/{sum(1 for (t, _, _) in succ[k].get((m, boat), {}) if t == task)}" for task in TASKS)
                   for k in runs]
            print(f"  {m:7s} {boat:8s}: {per[0]}  ->  {per[1]}")
    print("\nafter: exact McNemar test against FlowMo-WM on the same episodes (method-only / FlowMo-WM-only wins)")
    for m in MODELS[1:]:
        for boat in BOATS:
            ref, other = succ["after"].get(("flowmo", boat)), succ["after"].get((m, boat))
            if ref and other:
                keys = sorted(ref)
                t = mcnemar(np.array([other[k] for k in keys]), np.array([ref[k] for k in keys]))
                print(f"  {m:7s} {boat:8s}: {t['a_only']} / {t['b_only']}, p = {t['p']:.3g}")

    claims = {k: {r["id"]: r for r in rows(p / "claims.csv")} for k, p in runs.items()}
    print("\nclaims whose verdict changed (before -> after)")
    for cid, r in claims["after"].items():
        old = claims["before"].get(cid)
        if old and old["verdict"] != r["verdict"]:
            print(f"  {cid}: {old['verdict']} -> {r['verdict']}  ({r['claim']}; effect {r['effect']} "
                  f"[{r['effect_lo']}, {r['effect_hi']}])")
    for k, p in runs.items():
        print(f"\n{k}: " + "\n".join(line.strip("#* ") for line in (p / "claims.md").read_text().splitlines()[:3]
                                      if line.strip()))


if __name__ == "__main__":
    main()
