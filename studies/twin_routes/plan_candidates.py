"""The planner's candidates for the twin's routes, on validation planning, by PROTOCOL 25's rule (by hand).

Each candidate is one ``plan.planner`` setting for every learned method alike (``CANDIDATES``); ``base`` is
the profile's own. Three steps, each writing under ``--work`` or reading what the others wrote there:

- ``plan --candidate C --method M``: method M's success over the validation planning episodes
  (``flowmo.plan.cell.EPISODES["validation"]``, never the grid), ``--episodes`` per (boat, task, flow family)
  cell, its model file from ``--models`` (the shipped reference's by default), all ten families of a (boat,
  task) planned together as the workflow's learned cells are. One CSV per (C, M): ``plan-C-M.csv``, with each
  (boat, task) batch's seconds.
- ``ceiling --candidate C``: the same episodes planned over the true simulator (the ceiling at that setting),
  ``plan-C-ceiling.csv``.
- ``report``: for every candidate against ``base``, per boat: the four learned methods' successes pooled and
  paired episode by episode (exact McNemar, two-sided), per method and per task, the ceiling's, and the cost
  (rollouts per executed step, the learned methods' measured seconds, and the default run's job-minutes with
  the reference's learned cells and ceiling cells scaled by the measured ratios to base). The rule's verdict
  and the choice are printed and written to ``report.md``.

The models are those a planner candidate leaves untouched, so the rule's first condition (no model's held-out
pos@20 worse beyond its interval) holds by construction and the models' differential response (the ladder's)
is unchanged. A data candidate retrains them (``data_candidates.py``), and is planned here with ``--models``
and ``--candidate base``.

    W=/tmp/routes; S=studies/twin_routes/plan_candidates.py
    for c in base replan3 replan2 wide replan2_lean; do for m in flowmo lewm rssm tdmpc2; do echo "$c $m"; done; done |
        xargs -P 2 -n 2 sh -c '.venv/bin/python '$S' --work '$W' plan --candidate $0 --method $1'
    for c in base replan3 replan2 wide replan2_lean; do echo $c; done |
        xargs -P 2 -n 1 sh -c '.venv/bin/python '$S' --work '$W' ceiling --candidate $0'
    .venv/bin/python $S --work $W report
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np

from flowmo.io import write_csv
from flowmo.names import BOATS, MODELS

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, planning_options, read_rows

ROOT = Path(__file__).resolve().parents[2]
# name: (the plan.planner settings it changes, what it is). Cost is rollouts of the model per executed step.
CANDIDATES = {
    "base": ({}, "the default: 32 candidates x 3 iterations, 8 elites (4 carried), replanning every 5 steps"),
    "replan3": ({"replan_every": 3}, "replanning every 3 steps (5/3 the cost)"),
    "replan2": ({"replan_every": 2}, "replanning every 2 steps (2.5x the cost)"),
    "wide": ({"candidates": 48, "iterations": 2, "elites": 12, "carry_elites": 6},
             "48 candidates x 2 iterations, 12 elites (6 carried): the same rollouts per decision"),
    "replan2_lean": ({"replan_every": 2, "candidates": 20, "iterations": 2, "elites": 5, "carry_elites": 2},
                     "replanning every 2 steps with 20 candidates x 2 iterations, 5 elites (2 carried): about "
                     "the same rollouts per executed step"),
}
COLUMNS = ("candidate", "method", "boat", "task", "flow", "episode", "success", "final_distance", "seconds")
ROUTES = ("square", "zigzag")
CEILING_TIMED = ("boat", "task", "flow")  # the ceiling is timed per cell, a learned method per (boat, task)


def planner_config(cfg: dict, candidate: str) -> dict:
    if candidate not in CANDIDATES:
        raise SystemExit(f"unknown candidate {candidate!r}; expected one of {tuple(CANDIDATES)}")
    cfg = copy.deepcopy(cfg)
    cfg["plan"]["planner"].update(CANDIDATES[candidate][0])
    if cfg["plan"]["overrides"]:
        raise SystemExit("the profile gives per-method planner overrides; the candidates are for all alike")
    return cfg


def cost(cfg: dict, candidate: str) -> float:
    """Model rollouts per executed step: candidates x iterations / replan_every."""
    p = planner_config(cfg, candidate)["plan"]["planner"]
    return p["candidates"] * p["iterations"] / p["replan_every"]


def _rows(candidate, method, boat, task, flows, res, seconds) -> list[list]:
    return [[candidate, method, boat, task, flow, i, int(res[flow]["success"][i]),
             f"{res[flow]['final_distance'][i]:.4f}", f"{seconds:.1f}"]
            for flow in flows for i in range(len(res[flow]["success"]))]


def plan(cfg: dict, work: Path, candidate: str, method: str, models: Path, episodes: int) -> None:
    from flowmo.plan.cell import run_learned_cells

    cfg = planner_config(cfg, candidate)
    flows, rows, t_all = cfg["plan"]["flows"], [], time.perf_counter()
    for boat in BOATS:
        for task in cfg["plan"]["tasks"]:
            t0 = time.perf_counter()
            res = run_learned_cells(cfg, method, boat, task, flows, models / f"{method}.pt", log=lambda *a: None,
                                    n=episodes, episodes="validation")
            rows += _rows(candidate, method, boat, task, flows, res, time.perf_counter() - t0)
    write_csv(work / f"plan-{candidate}-{method}.csv", COLUMNS, rows)
    print(f"{candidate}/{method}: {_summary(rows)} ({time.perf_counter() - t_all:.0f} s)", flush=True)


def ceiling(cfg: dict, work: Path, candidate: str, episodes: int) -> None:
    from flowmo.plan.cell import plan_ceiling

    cfg = planner_config(cfg, candidate)
    rows, t_all = [], time.perf_counter()
    for boat in BOATS:
        for task in cfg["plan"]["tasks"]:
            for flow in cfg["plan"]["flows"]:
                t0 = time.perf_counter()
                res = plan_ceiling(cfg, boat, task, flow, episodes, "validation", log=lambda *a: None)
                rows += _rows(candidate, "ceiling", boat, task, [flow], {flow: res}, time.perf_counter() - t0)
    write_csv(work / f"plan-{candidate}-ceiling.csv", COLUMNS, rows)
    print(f"{candidate}/ceiling: {_summary(rows)} ({time.perf_counter() - t_all:.0f} s)", flush=True)


def _summary(rows) -> str:
    boat, success = COLUMNS.index("boat"), COLUMNS.index("success")
    return ", ".join(f"{b} {sum(r[success] for r in rows if r[boat] == b)}/{sum(r[boat] == b for r in rows)}"
                     for b in BOATS)


def read(work: Path, candidate: str, method: str) -> list[dict] | None:
    path = work / f"plan-{candidate}-{method}.csv"
    return read_rows(path, COLUMNS) if path.exists() else None


def successes(rows, boat, task=None) -> np.ndarray:
    return np.array([int(r["success"]) for r in rows if r["boat"] == boat and (task is None or r["task"] in task)])


def _seconds(rows, timed=("boat", "task")) -> float:
    """A file's seconds, each timed unit counted once: a learned method's (boat, task) batches, or the
    ceiling's (boat, task, flow) cells (``timed``)."""
    return sum({tuple(r[k] for k in timed): float(r["seconds"]) for r in rows}.values())


def rate_text(k, n) -> str:
    """``k/n (p % [lo, hi])`` with the Wilson interval."""
    from flowmo.stats import wilson

    lo, hi = wilson(k, n)
    return f"{k}/{n} ({100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}])"


def projected(jobs: Path, learned: float, ceiling: float) -> float:
    """The default run's job-minutes: the reference's ``jobs.csv`` with its learned cells' time scaled by
    ``learned`` and its ceiling cells' by ``ceiling`` (the candidate's measured seconds over base's)."""
    scale = {"plan_cells_learned": learned, "plan_cell_ceiling": ceiling}
    return sum(float(r["s"]) * scale.get(r["rule"], 1.0) for r in read_rows(jobs, ("rule", "s"))) / 60


def _shown(path: Path) -> str:
    return str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)


def _mcnemar_text(t: dict) -> str:
    return f"{t['a_only']} won, {t['b_only']} lost, p = {t['p']:.3f}"


def _verdict(candidate: str, twin: dict, triangle: dict, fits: bool) -> str:
    """The rule's two tests: the twin up by the exact McNemar test at two-sided 5 %, the triangle not down."""
    if candidate == "base":
        return "baseline"
    up = twin["p"] < 0.05 and twin["a_only"] > twin["b_only"]
    down = triangle["p"] < 0.05 and triangle["b_only"] > triangle["a_only"]
    if not up or down:
        return "no"
    return "yes" if fits else "yes, beyond the allowance"


def report(cfg: dict, work: Path, jobs: Path) -> str:
    from flowmo.estimate import ALLOWANCE_MIN
    from flowmo.stats import mcnemar

    base = {m: read(work, "base", m) for m in MODELS}
    if any(v is None for v in base.values()):
        raise SystemExit(f"{work}: the base candidate is not planned for every learned method")
    base_s, base_ceil = sum(_seconds(base[m]) for m in MODELS), read(work, "base", "ceiling")
    base_min = projected(jobs, 1.0, 1.0)
    tasks = cfg["plan"]["tasks"]
    lines = ["# The planner's candidates on validation planning (PROTOCOL 25's rule)", "",
             "Pooled over the four learned methods' paired validation episodes; exact McNemar against base "
             "(won: the candidate succeeded where base failed). Cost: model rollouts per executed step, the "
             "four methods' measured seconds, and the default run's job-minutes projected from "
             f"{_shown(jobs)} (half of them is the least wall time on 2 cores; the allowance is "
             f"{ALLOWANCE_MIN} min).", "",
             "| candidate | what | cost | seconds | default job-min | twin | McNemar twin | twin routes | "
             "triangle | McNemar triangle | ceiling twin / triangle | passes |", "|---" * 12 + "|"]
    per_method = ["", "Per method, twin successes per task, all twin, McNemar p against base, triangle:", "",
                  "| candidate | method | " + " | ".join(tasks) + " | twin | p | triangle |",
                  "|---" * (len(tasks) + 5) + "|"]
    verdicts = {}
    for c, (_, what) in CANDIDATES.items():
        runs = {m: read(work, c, m) for m in MODELS}
        if any(v is None for v in runs.values()):
            continue
        pooled = {b: (np.concatenate([successes(runs[m], b) for m in MODELS]),
                      np.concatenate([successes(base[m], b) for m in MODELS])) for b in BOATS}
        tests = {b: mcnemar(*pooled[b]) for b in BOATS}
        routes = np.concatenate([successes(runs[m], "twin", ROUTES) for m in MODELS])
        ceil = read(work, c, "ceiling")
        ceil_s = "not run" if ceil is None else " / ".join(
            f"{successes(ceil, b).sum()}/{len(successes(ceil, b))}" for b in BOATS)
        secs = sum(_seconds(runs[m]) for m in MODELS)
        ceil_ratio = 1.0 if ceil is None or base_ceil is None else \
            _seconds(ceil, CEILING_TIMED) / _seconds(base_ceil, CEILING_TIMED)
        minutes = projected(jobs, secs / base_s, ceil_ratio)
        # within the allowance on 2 cores; the default already beyond it, a candidate that adds no time (5 %)
        fits = minutes / 2 <= ALLOWANCE_MIN or minutes <= 1.05 * base_min
        verdicts[c] = (_verdict(c, tests["twin"], tests["triangle"], fits), pooled["twin"][0].sum(),
                       len(pooled["twin"][0]), cost(cfg, c))
        tw, tr = pooled["twin"][0], pooled["triangle"][0]
        lines.append(f"| {c} | {what} | {cost(cfg, c):.1f} | {secs:.0f} | {minutes:.0f} | "
                     f"{rate_text(tw.sum(), len(tw))} | {_mcnemar_text(tests['twin'])} | "
                     f"{routes.sum()}/{len(routes)} | {rate_text(tr.sum(), len(tr))} | "
                     f"{_mcnemar_text(tests['triangle'])} | {ceil_s} | {verdicts[c][0]} |")
        for m in MODELS:
            twin, twin_base = successes(runs[m], "twin"), successes(base[m], "twin")
            tri = successes(runs[m], "triangle")
            per_method.append(f"| {c} | {m} | " + " | ".join(str(successes(runs[m], "twin", (t,)).sum()) for t in tasks)
                              + f" | {rate_text(twin.sum(), len(twin))} | {mcnemar(twin, twin_base)['p']:.3f} | "
                              f"{rate_text(tri.sum(), len(tri))} |")
    text = "\n".join(lines + per_method + ["", _choice(verdicts)]) + "\n"
    (work / "report.md").write_text(text)
    return text


def _choice(verdicts: dict) -> str:
    """The rule: among the candidates that pass, the best twin validation planning wins; within a tie
    (overlapping Wilson intervals), the cheaper."""
    from flowmo.stats import wilson

    passed = {c: v for c, v in verdicts.items() if v[0] == "yes"}
    beyond = [c for c, v in verdicts.items() if v[0].startswith("yes,")]
    if not passed:
        return ("Choice: no candidate passes" + (f" within the allowance ({', '.join(beyond)} pass(es) the tests, "
                "beyond it)" if beyond else "") + "; the default keeps its planner.")
    best = max(passed, key=lambda c: passed[c][1])
    lo_best = wilson(passed[best][1], passed[best][2])[0]
    tied = [c for c, v in passed.items() if wilson(v[1], v[2])[1] >= lo_best]
    pick = min(tied, key=lambda c: (passed[c][3], -passed[c][1]))
    return (f"Choice: {pick} (passing: {', '.join(passed)}; best twin {best}; tied with it: {', '.join(tied)}; "
            f"the cheapest of those by rollouts per step).")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    planning_options(ap, "folder of the plan CSVs and report.md")
    ap.add_argument("--models", type=Path, default=ROOT / "reference" / "default" / "models",
                    help="folder of the four model files (<method>.pt)")
    ap.add_argument("--jobs", type=Path, default=ROOT / "reference" / "default" / "jobs.csv",
                    help="the default run's job times the report scales (the reference's)")
    ap.add_argument("--candidate", default="base")
    ap.add_argument("--method", choices=MODELS)
    ap.add_argument("step", choices=("plan", "ceiling", "report"))
    args = ap.parse_args()
    cfg = load_profiles(args.profile)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    if args.step == "report":
        print(report(cfg, work, args.jobs), end="")
        return
    import torch

    torch.set_num_threads(args.threads)
    if args.step == "plan":
        if args.method is None:
            raise SystemExit("plan needs --method")
        plan(cfg, work, args.candidate, args.method, args.models, args.episodes)
    else:
        ceiling(cfg, work, args.candidate, args.episodes)


if __name__ == "__main__":
    main()
