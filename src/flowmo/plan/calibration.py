"""The LOS half of Table 1 against the paper's: success with Wilson intervals, distance, energy, steps,
per task, per flow family and against flow strength (``paper/PROTOCOL.md`` section 15); and every method's
failure against flow strength (``write_failure_by_strength``).

An episode's flow strength is the flow's peak speed over the workspace divided by the boat's still-water
top speed.  ``calibration_rows`` reduces one controller's episodes on one boat to rows of
``CALIBRATION_COLUMNS``; ``write_los_calibration`` does it for the grid's LOS cells (the workflow's
``los_calibration`` stage, read by ``figures/los_calibration.pdf``), ``flowmo calibrate-los`` for
episodes it runs itself at any count.
"""

from __future__ import annotations

import csv

import numpy as np

from flowmo.io import write_csv
from flowmo.names import BOATS, DIAGNOSTICS, FLOW_FAMILIES, LOS_METHODS, TASKS
from flowmo.paper.values import TABLE1
from flowmo.plan.cell import PlanError, cell_episodes, read_cells
from flowmo.sim import top_speed
from flowmo.stats import wilson

#: The search of the LOS controllers' unstated details (PROTOCOL 15, studies/los_calibration/search_los.py) fitted
#: these Table 1 entries: the honest controllers' final distance, energy and steps (its objective) and their success
#: (its constraint), on both boats; Oracle-Flow LOS was left out. The claims check marks each of them "fitted":
#: a value fitted to the paper's is not evidence that it reproduces.
LOS_SEARCH_METHODS = ("pid_los", "noflow_los", "estimator_los")
LOS_SEARCH_OBJECTIVE = ("final_distance", "energy", "steps")
LOS_SEARCH_CONSTRAINT = ("success_pct",)


def fitted_entries() -> set[tuple[str, str, str]]:
    """The (method, boat, quantity) entries of Table 1 that the LOS search fitted."""
    return {(m, b, q) for m in LOS_SEARCH_METHODS for b in BOATS for q in (*LOS_SEARCH_CONSTRAINT,
                                                                         *LOS_SEARCH_OBJECTIVE)}

#: The paper's LOS block of Table 1: success %, final distance, energy, steps, per (controller, boat).
PAPER_LOS = {key: row for key, row in TABLE1.items() if key[0] in LOS_METHODS}
#: Edges of the flow-strength bins (the last is open).
STRENGTH_BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, np.inf)
CALIBRATION_COLUMNS = ("boat", "method", "group", "value", "episodes", "successes", "success_pct", "lo_pct",
                       "hi_pct", "final_distance", "energy", "steps", "paper_success_pct", "paper_final_distance",
                       "paper_energy", "paper_steps")


def flow_strength(boat, params, flows) -> np.ndarray:
    """Each episode's flow strength: the flow's peak speed over the workspace over the boat's top speed."""
    return np.array([f.peak_speed() for f in flows]) / top_speed(boat, params)


def cell_strengths(cfg, boat, task, flow, n: int | None = None) -> np.ndarray:
    """The flow strengths of a grid cell's episodes, drawn again as the cell drew them (cheap: no simulation)."""
    _, params, flows = cell_episodes(cfg, boat, task, flow, n)
    return flow_strength(boat, params, flows)


def strength_bin(strength) -> np.ndarray:
    """Each strength's ``STRENGTH_BINS`` bin index."""
    return np.digitize(strength, STRENGTH_BINS[1:-1])


def strength_bin_label(b: int) -> str:
    lo, hi = STRENGTH_BINS[b], STRENGTH_BINS[b + 1]
    return f"{lo:.1f}+" if np.isinf(hi) else f"{lo:.1f}-{hi:.1f}"


def calibration_rows(boat, method, success, final_distance, energy, steps, task_of, flow_of, strength):
    """Rows (CALIBRATION_COLUMNS) for one controller on one boat from its per-episode arrays: the whole
    block (with the paper's entry), then per task, per flow family and per flow-strength bin."""
    ok = np.asarray(success, dtype=bool)

    def row(group, value, sel, extra=("", "", "", "", "", "", "")):
        k, n = int(ok[sel].sum()), int(sel.sum())
        lo, hi = wilson(k, n)
        return [boat, method, group, value, n, k, f"{100 * k / n:.2f}", f"{100 * lo:.2f}", f"{100 * hi:.2f}", *extra]

    everything = np.ones(ok.size, dtype=bool)
    paper = PAPER_LOS[(method, boat)]
    means = (f"{np.mean(final_distance):.4f}", f"{np.mean(energy[ok]):.3f}" if ok.any() else "",
             f"{np.mean(steps[ok]):.2f}" if ok.any() else "")
    rows = [row("all", "all", everything, (*means, *map(str, paper)))]
    rows += [row("task", t, task_of == t) for t in TASKS if (task_of == t).any()]
    rows += [row("flow", f, flow_of == f) for f in FLOW_FAMILIES if (flow_of == f).any()]
    bins = strength_bin(strength)
    rows += [row("strength", strength_bin_label(b), bins == b) for b in range(len(STRENGTH_BINS) - 1)
             if (bins == b).any()]
    return rows


def write_los_calibration(*cells, cfg, summary, calibration) -> str:
    """The grid's LOS cell CSVs (``cells``; learned cells among them are ignored) to ``calibration``, each
    controller's whole-block success checked against the grid's ``summary`` of the same cells.

    (The workflow makes this after the summary: a job with the grid's 320 LOS cells as inputs that is ready
    while the models train made Snakemake's scheduler re-read their sizes continuously, taking a core.)
    """
    rows = [r for r in read_cells(cells) if r["method"] in LOS_METHODS]
    if not rows:
        raise PlanError("no LOS cells among the inputs")
    episodes = {(r["method"], r["boat"], r["task"], r["flow"], int(r["episode"])): r for r in rows}
    out = []
    for boat in BOATS:
        cells_here = sorted({(t, f) for (m, b, t, f, _) in episodes if b == boat},
                            key=lambda c: (TASKS.index(c[0]), FLOW_FAMILIES.index(c[1])))
        if not cells_here:
            continue
        strength, task_of, flow_of, keys = [], [], [], []
        for task, flow in cells_here:
            s = cell_strengths(cfg, boat, task, flow)
            strength.append(s)
            task_of += [task] * len(s)
            flow_of += [flow] * len(s)
            keys += [(task, flow, i) for i in range(len(s))]
        strength, task_of, flow_of = np.concatenate(strength), np.array(task_of), np.array(flow_of)
        for method in LOS_METHODS:
            got = [episodes.get((method, boat, *k)) for k in keys]
            if all(g is None for g in got):
                continue
            if any(g is None for g in got):
                raise PlanError(f"{method} on the {boat}: its LOS cells do not cover every episode of the grid")
            out += calibration_rows(boat, method, np.array([int(g["success"]) for g in got]),
                                    np.array([float(g["final_distance"]) for g in got]),
                                    np.array([float(g["energy"]) for g in got]),
                                    np.array([int(g["steps"]) for g in got], dtype=np.float64),
                                    task_of, flow_of, strength)
    with open(summary, newline="") as f:
        grid = {(r["method"], r["boat"]): r["successes"] for r in csv.DictReader(f)
                if r["task"] == "all" and r["flow"] == "all"}
    for r in out:
        if r[2] == "all" and grid.get((r[1], r[0])) != str(r[5]):
            raise PlanError(f"{summary}: {r[1]} on the {r[0]} has {grid.get((r[1], r[0]))} successes there but "
                            f"{r[5]} in its cells: the summary is not of these cells")
    return write_csv(calibration, CALIBRATION_COLUMNS, out)


#: Every grid episode's flow strength (the same for every method: the episodes are shared).
STRENGTH_COLUMNS = ("boat", "task", "flow", "episode", "strength")
#: Failure against flow strength, per (method, boat, strength bin), with 95 % Wilson intervals.
FAILURE_BY_STRENGTH_COLUMNS = ("method", "boat", "bin", "episodes", "failures", "failure_pct", "lo_pct", "hi_pct",
                               "mean_strength")


def write_failure_by_strength(cfg, episodes, strengths, table, ceiling=None) -> str:
    """Every method's failure against flow strength relative to the boat's authority (the Discussion's "when the
    ambient flow magnitude exceeds the vehicle's effective control authority"): from the grid's episodes
    (``episodes``, ``results/plan/episodes.csv``), each episode's strength (``strengths``: the cells' own
    episodes drawn again, no simulation) and the failure % with Wilson intervals of every (method, boat,
    ``STRENGTH_BINS`` bin) (``table``). ``ceiling`` (``results/plan/ceiling_episodes.csv``): the planner's
    ceiling's episodes, the first of each cell's, whose rows follow the methods'."""
    rows = read_cells([episodes])
    diagnostic = read_cells([ceiling]) if ceiling is not None else []
    if any(r["method"] not in DIAGNOSTICS for r in diagnostic):
        raise PlanError(f"{ceiling}: holds episodes of a method that is not a diagnostic")
    out_strength, out_table = [], []
    for boat in BOATS:
        mine = [r for r in rows if r["boat"] == boat]
        if not mine:
            continue
        keys = sorted({(r["task"], r["flow"], int(r["episode"])) for r in mine},
                      key=lambda k: (TASKS.index(k[0]), FLOW_FAMILIES.index(k[1]), k[2]))
        strength = {}
        for task, flow in dict.fromkeys((t, f) for t, f, _ in keys):
            s = cell_strengths(cfg, boat, task, flow, 1 + max(i for t, f, i in keys if (t, f) == (task, flow)))
            strength.update({(task, flow, i): float(v) for i, v in enumerate(s)})
        out_strength += [[boat, t, f, i, f"{strength[(t, f, i)]:.6f}"] for t, f, i in keys]
        theirs = [r for r in diagnostic if r["boat"] == boat]
        for method in dict.fromkeys(r["method"] for r in mine + theirs):
            got = {(r["task"], r["flow"], int(r["episode"])): int(r["success"]) for r in mine + theirs
                   if r["method"] == method}
            met = [k for k in keys if k in got]  # a diagnostic meets a part of the grid, a method all of it
            if len(met) < len(got):
                raise PlanError(f"{ceiling}: {method} on the {boat} has episodes that are not the grid's")
            if method not in DIAGNOSTICS and len(met) < len(keys):
                raise PlanError(f"{episodes}: {method} on the {boat} did not meet every episode of the grid")
            s = np.array([strength[k] for k in met])
            failed = np.array([1 - got[k] for k in met], dtype=bool)
            bins = strength_bin(s)
            for b in range(len(STRENGTH_BINS) - 1):
                sel = bins == b
                if not sel.any():
                    continue
                k, n = int(failed[sel].sum()), int(sel.sum())
                lo, hi = wilson(k, n)
                out_table.append([method, boat, strength_bin_label(b), n, k, f"{100 * k / n:.2f}", f"{100 * lo:.2f}",
                                  f"{100 * hi:.2f}", f"{s[sel].mean():.4f}"])
    if not out_strength:
        raise PlanError(f"{episodes}: no planning episodes")
    write_csv(strengths, STRENGTH_COLUMNS, out_strength)
    return write_csv(table, FAILURE_BY_STRENGTH_COLUMNS, out_table)
