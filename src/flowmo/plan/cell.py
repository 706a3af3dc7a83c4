"""One cell of the planning grid: (method, boat, task, flow family), its episodes, and the grid's summary.

A cell's episodes come from the master seed and the cell's (boat, task, flow
family) with the episode number, never from the method: every method meets
the same starts, goals, physical parameters and flow instances, so
comparisons are paired.  LOS cells import neither torch nor the models; a
learned cell loads its trained model and runs the shared sampling planner
over it; a cell of the planner's ceiling (``ceiling``, a diagnostic, not one
of the paper's methods) runs the same planner over the true simulator, on the
first ``plan.ceiling.episodes`` of the cell's episodes.

Outputs of a cell: a CSV with one row per episode (success, final distance
to the terminal goal, energy, steps) and a compressed ``.npz`` of the
trajectories (poses, actions, goals) for the figures.  ``summarize`` reduces
every cell CSV of the grid to ``results/plan/summary.csv``.
"""

from __future__ import annotations

import numpy as np

from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes, npz_bytes, read_csv_rows, write_csv
from flowmo.names import BOATS, DIAGNOSTICS, FLOW_FAMILIES, LOS_METHODS, METHODS, TASKS
from flowmo.plan.los import LOSSettings
from flowmo.plan.planner import CEMPlanner, PlannerSettings
from flowmo.plan.runner import run_los, run_planned
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for
from flowmo.sim import make_flow, sample_vehicle

CSV_COLUMNS = ("method", "boat", "task", "flow", "episode", "success", "final_distance", "energy", "steps")


class PlanError(FlowmoError, ValueError):
    """A bad cell request or a cell file that is not what it should be."""


def check_cell(method: str, boat: str, task: str, flow: str) -> None:
    for value, allowed, what in ((method, METHODS + DIAGNOSTICS, "method"), (boat, BOATS, "boat"),
                                 (task, TASKS, "task"), (flow, FLOW_FAMILIES, "flow family")):
        if value not in allowed:
            raise PlanError(f"unknown {what} {value!r}; expected one of {tuple(allowed)}")


#: The seed namespaces of a cell's episodes and of its planner's draws: the grid's, and the validation
#: episodes' (``studies/recipe/select_recipe.py``), which share no episode or draw with the grid.
EPISODES = {"grid": ("plan-episode", "planner"), "validation": ("plan-validation", "planner-validation")}


def cell_episodes(cfg: dict, boat: str, task: str, flow: str, n: int | None = None, episodes: str = "grid"):
    """The cell's episodes, the same for every method: task instances, (n, P) physical parameters, flows.

    Episode i is drawn from the generator of (seed, "plan-episode", boat, task, flow, i) alone, so the
    first k episodes of a cell do not depend on how many the cell has; ``episodes="validation"`` draws
    them from the validation namespace instead (``EPISODES``).
    """
    if episodes not in EPISODES:
        raise PlanError(f"unknown episode namespace {episodes!r}; expected one of {tuple(EPISODES)}")
    n = int(cfg["plan"]["episodes"]) if n is None else int(n)
    instances, params, flows = [], [], []
    for i in range(n):
        rng = rng_for(cfg["seed"], EPISODES[episodes][0], boat, task, flow, i)
        instances.append(sample_task(task, rng))
        params.append(sample_vehicle(boat, rng, cfg["sim"]["boats"]).values)
        flows.append(make_flow(flow, rng, cfg["sim"]["flows"]))
    return instances, np.stack(params), flows


def grid_episodes(cfg: dict, boat: str, tasks, flows, n: int):
    """The first ``n`` episodes of every (task, flow family) cell for ``boat``, as one batch: task instances,
    (N, P) physical parameters, flows, and each episode's task and flow family (N,) arrays."""
    insts, params, fl, task_of, flow_of = [], [], [], [], []
    for task in tasks:
        for flow in flows:
            i, p, f = cell_episodes(cfg, boat, task, flow, n)
            insts += i
            params.append(p)
            fl += f
            task_of += [task] * n
            flow_of += [flow] * n
    return insts, np.concatenate(params), fl, np.array(task_of), np.array(flow_of)


def planner_settings(planner: dict) -> tuple[PlannerSettings, int]:
    """The planner's settings and the executed steps per decision from a ``plan.planner`` section (a learned
    cell's job config holds its method's own, ``flowmo.stages.planner_for``)."""
    p = dict(planner)
    replan_every = p.pop("replan_every")
    return PlannerSettings(**p), replan_every


def run_cell(cfg: dict, method: str, boat: str, task: str, flow: str, model_file=None, log=print) -> dict:
    """Run the cell's episodes under ``method`` (its trained ``model_file`` for learned methods)."""
    check_cell(method, boat, task, flow)
    if method not in LOS_METHODS + DIAGNOSTICS:
        return run_learned_cells(cfg, method, boat, task, [flow], model_file, log)[flow]
    if method == "ceiling":
        if model_file is not None:
            raise PlanError("the planner's ceiling plans over the true simulator and takes no model file")
        cap = cfg["plan"]["ceiling"]["episodes"]
        res = plan_ceiling(cfg, boat, task, flow, None if cap is None else min(int(cap), int(cfg["plan"]["episodes"])),
                           log=log)
    else:
        if model_file is not None:
            raise PlanError(f"{method} is a LOS controller and takes no model file")
        instances, params, flows = cell_episodes(cfg, boat, task, flow)
        settings = LOSSettings.from_config(cfg["plan"]["los"])
        res = run_los(method, [boat] * len(instances), params, flows, instances, float(cfg["sim"]["dt"]),
                      int(cfg["sim"]["substeps"]), settings)
        res["instances"] = instances
    _log_result(log, method, boat, task, flow, res)
    return res


def _log_result(log, method, boat, task, flow, res) -> None:
    log(f"{method}/{boat}/{task}/{flow}: success {int(res['success'].sum())}/{len(res['success'])}, mean final "
        f"distance {res['final_distance'].mean():.3f} m, mean steps {res['steps'].mean():.1f}")


def plan_ceiling(cfg: dict, boat: str, task: str, flow: str, n=None, episodes: str = "grid", log=print) -> dict:
    """The shared planner over the true simulator on the first ``n`` episodes of the cell (``cell_episodes``
    of the namespace ``episodes``), with the cell's planner generator of that same namespace: the ceiling
    cell's results (``run_cell``) with their ``instances``, and the same for any planner setting a study
    gives in ``cfg``. Drawing both from one namespace here keeps the episodes and the planner's draws
    paired."""
    from flowmo.plan.oracle import run_oracle_planned

    instances, params, flows = cell_episodes(cfg, boat, task, flow, n, episodes)
    settings, replan_every = planner_settings(cfg["plan"]["planner"])
    log(f"ceiling/{boat}/{task}/{flow}: {len(instances)} episodes, planner {settings} over the true simulator, "
        f"replanning every {replan_every} steps")
    res = run_oracle_planned(boat, instances, params, flows, settings, replan_every,
                             rng_for(cfg["seed"], EPISODES[episodes][1], "ceiling", boat, task, flow),
                             float(cfg["sim"]["dt"]), int(cfg["sim"]["substeps"]))
    res["instances"] = instances
    return res


def run_learned_cells(cfg: dict, method: str, boat: str, task: str, flows, model_file, log=print, n=None,
                      episodes: str = "grid") -> dict:
    """The learned ``method``'s cells of (``boat``, ``task``) and each of ``flows``, planned together in
    lock-step as one batch of episodes; {flow: the cell's results}.

    Each cell keeps its own episodes and its own planner generator (a block of the planner's), so a cell
    planned with others makes the draws it makes alone; only the float order of the batched products can
    differ (paper/PROTOCOL.md, section 21). The cells share the task, hence the step limit. Each decision
    plans the episodes still running only (``run_planned``'s ``live_only``). ``n`` and ``episodes`` pick
    the first ``n`` episodes of each cell and their namespace (``cell_episodes``, ``EPISODES``).
    """
    for flow in flows:
        check_cell(method, boat, task, flow)
    if method in LOS_METHODS + DIAGNOSTICS:
        raise PlanError(f"{method} is not a learned planner")
    if model_file is None:
        raise PlanError(f"{method} is a learned planner and needs its trained model (--in model_file=...)")
    import torch

    from flowmo.checkpoints import load_model
    from flowmo.device import resolve_device
    from flowmo.plan.predictor import ModelPredictor

    cells = [cell_episodes(cfg, boat, task, flow, n, episodes) for flow in flows]
    instances = [i for c in cells for i in c[0]]
    params = np.concatenate([c[1] for c in cells])
    flow_fields = [f for c in cells for f in c[2]]
    counts = [len(c[0]) for c in cells]
    n = len(instances)
    dt, substeps = float(cfg["sim"]["dt"]), int(cfg["sim"]["substeps"])
    boats = [boat] * n
    rollout = cfg["plan"]["rollout"]
    # ONNX Runtime's rollout runs on the CPU, so "auto" means the CPU there; an explicit "cuda" is refused
    device = torch.device("cpu") if rollout == "onnxruntime" and cfg["plan"]["device"] == "auto" else \
        resolve_device(cfg["plan"]["device"], "plan.device")
    model, made = load_model(model_file, expect_model=method, cfg=cfg, device=device)
    settings, replan_every = planner_settings(cfg["plan"]["planner"])
    predictor = ModelPredictor(model, boats, made["image_size"], device=device, hull_scale=made["hull_scale"],
                               rollout=rollout)
    blocks = [(rng_for(cfg["seed"], EPISODES[episodes][1], method, boat, task, flow), k)
              for flow, k in zip(flows, counts)]
    planner = CEMPlanner(settings, np.full(n, boat == "twin"), blocks)
    log(f"{method}/{boat}/{task}/{'+'.join(flows)}: {n} episodes ({len(flows)} cell(s) together), planner "
        f"{settings}, replanning every {replan_every} steps on {device}, {torch.get_num_threads()} torch threads, "
        f"rollouts by {rollout}")
    res = run_planned(predictor, planner, boats, params, flow_fields, instances, dt, substeps, replan_every,
                      live_only=True)
    out, start = {}, 0
    for flow, k, cell in zip(flows, counts, cells):
        out[flow] = {key: value[start:start + k] for key, value in res.items()}
        out[flow]["instances"] = cell[0]
        start += k
        _log_result(log, method, boat, task, flow, out[flow])
    return out


def cell_rows(method, boat, task, flow, res) -> list[list]:
    """One row (CSV_COLUMNS) per episode of a cell's results."""
    return [[method, boat, task, flow, i, int(res["success"][i]), f"{res['final_distance'][i]:.6f}",
             f"{res['energy'][i]:.6f}", int(res["steps"][i])] for i in range(len(res["success"]))]


def trajectory_arrays(res) -> dict:
    """Compact trajectories: poses up to each episode's stop (NaN after), actions, goals (padded), counts."""
    tracker = Tracker(res["instances"])
    return {
        "poses": res["poses"].astype(np.float32),
        "actions": res["actions"].astype(np.float32),
        "goals": tracker.goals.astype(np.float32),
        "n_goals": tracker.n_goals.astype(np.int64),
        "steps": res["steps"].astype(np.int64),
        "success": res["success"].astype(bool),
    }


def _write_cell_files(method, boat, task, flow, res, csv, trajectories) -> None:
    """A cell's ``trajectories`` and ``csv``, atomically (trajectories first, the CSV last)."""
    atomic_write_bytes(trajectories, npz_bytes(trajectory_arrays(res)))
    write_csv(csv, CSV_COLUMNS, cell_rows(method, boat, task, flow, res))


def write_cell(cfg, method, boat, task, flow, csv, trajectories, model_file=None, log=print) -> dict:
    """Run one cell and write its ``csv`` and ``trajectories``."""
    res = run_cell(cfg, method, boat, task, flow, model_file, log)
    _write_cell_files(method, boat, task, flow, res, csv, trajectories)
    return res


def write_learned_cells(cfg, method, boat, task, model_file, cells, log=print) -> dict:
    """Plan the learned ``method``'s cells of (``boat``, ``task``) for every family of ``plan.flows`` together
    (``run_learned_cells``) and write each cell's files as ``write_cell`` would, under the directory ``cells``:
    ``<flow>.trajectories.npz`` and ``<flow>.csv``."""
    from pathlib import Path

    flows = list(cfg["plan"]["flows"])
    got = run_learned_cells(cfg, method, boat, task, flows, model_file, log)
    for flow in flows:
        _write_cell_files(method, boat, task, flow, got[flow], Path(cells) / f"{flow}.csv",
                          Path(cells) / f"{flow}.trajectories.npz")
    return got


def load_trajectories(path) -> dict:
    """A cell's trajectories file, checked for its arrays."""
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise PlanError(f"{path}: not a readable trajectories file ({e})") from None
    missing = {"poses", "actions", "goals", "n_goals", "steps", "success"} - set(arrays)
    if missing:
        raise PlanError(f"{path}: trajectories file lacks {sorted(missing)}")
    return arrays


# ---- the grid's summary -------------------------------------------------------------------------------------

SUMMARY_COLUMNS = ("method", "boat", "task", "flow", "episodes", "successes", "success_pct", "failure_pct",
                   "final_distance", "energy", "steps")


def read_cells(paths) -> list[dict]:
    rows = []
    for p in sorted(map(str, paths)):
        header, got = read_csv_rows(p, PlanError)
        if tuple(header) != CSV_COLUMNS:
            raise PlanError(f"{p}: not a planning cell CSV (columns {header}, expected {list(CSV_COLUMNS)})")
        if not got:
            raise PlanError(f"{p}: planning cell CSV has no episodes")
        rows.extend(got)
    return rows


def summarize(*cells, summary, episodes=None) -> str:
    """Aggregate the ``cells``' CSVs to the paper's quantities; write ``summary`` (CSV) and return its text.

    ``episodes`` (if given): every cell's episode rows in one CSV, in the summary's order of methods, boats,
    tasks and families, for the claims check's paired comparisons (every method meets the same episodes).

    Rows with task = flow = "all": per method and boat (the planning table): success %, final distance
    averaged over all episodes, energy and steps averaged over successful episodes (empty if none).
    Rows per task (flow "all": the success-per-task panels) and per flow family (task "all": the
    failure-by-flow heatmaps) carry the same columns.
    """
    rows = read_cells(cells)
    columns = {c: [r[c] for r in rows] for c in ("method", "boat", "task", "flow", "episode")}
    if len(set(zip(*columns.values()))) != len(rows):
        raise PlanError("planning cells overlap: an episode appears twice")
    method, boat, task, flow = (np.array(columns[c]) for c in ("method", "boat", "task", "flow"))
    success = np.array([int(r["success"]) for r in rows], dtype=bool)
    dist = np.array([float(r["final_distance"]) for r in rows])
    energy = np.array([float(r["energy"]) for r in rows])
    steps = np.array([int(r["steps"]) for r in rows], dtype=np.float64)
    canon = {"method": METHODS + DIAGNOSTICS, "boat": BOATS, "task": TASKS, "flow": FLOW_FAMILIES}
    if episodes is not None:  # rows in the canonical order of methods, boats, tasks, families, then by episode
        rank = {k: {name: i for i, name in enumerate(names)} for k, names in canon.items()}
        keys = [np.array([rank[k][v] for v in columns[k]]) for k in canon]
        order = np.lexsort((np.array(columns["episode"], dtype=np.int64), *reversed(keys)))  # the last key first
        write_csv(episodes, CSV_COLUMNS, [list(rows[i].values()) for i in order.tolist()])
    present = {}
    for k, names in canon.items():
        seen = set(columns[k])
        present[k] = [v for v in names if v in seen]

    out_rows = []
    for m in present["method"]:
        for b in present["boat"]:
            of = (method == m) & (boat == b)
            groups = [("all", "all")] + [(t, "all") for t in present["task"]] + \
                [("all", f) for f in present["flow"]]
            for t, f in groups:
                sel = of
                if t != "all":
                    sel = sel & (task == t)
                if f != "all":
                    sel = sel & (flow == f)
                n, k = int(sel.sum()), int(success[sel].sum())
                if n == 0:
                    continue
                ok = sel & success
                out_rows.append([m, b, t, f, n, k, f"{100 * k / n:.2f}", f"{100 * (n - k) / n:.2f}",
                                 f"{dist[sel].mean():.4f}", f"{energy[ok].mean():.3f}" if k else "",
                                 f"{steps[ok].mean():.2f}" if k else ""])
    return write_csv(summary, SUMMARY_COLUMNS, out_rows)
