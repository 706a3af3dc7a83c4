"""A run's wall time on this machine, projected before running it, from a reference run's job times.

A reference (``flowmo reference``) keeps two tables of its run: ``jobs.csv``, every job's measured seconds (its
``benchmark:`` file, by that file's path, with its rule and stage), and ``units.csv``, a few units of the work
timed on the reference's machine right after the run (``UNITS``: one training step of each model, a few planning
decisions of each learned method at the grouped job's batch, one LOS cell). ``flowmo estimate`` times the same
units here (under two minutes on 2 cores) and scales each reference job by the ratio of its kind's unit here to
the reference's (``scale_for``):

* a training by its model's training step;
* a learned planning job by its method's decisions;
* another torch job (evaluation, probes, ablation) by the geometric mean of the four training steps' ratios;
* every other job (simulation, the LOS and ceiling cells, summaries, figures) by the LOS cell's, numpy's work.

The scaled job times are scheduled as the workflow runs them (``flowmo.tools.time_split.project``: the rules'
threads and priorities on ``--cores``): that schedule is the projection. Beside it, the same schedule of the
reference's own job times and the reference's measured wall time (``reference/runs.csv``) say how near the
schedule comes to a real run (it omits the scheduler's gaps; and it follows this checkout's priorities, which
the reference run may not have had).
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

from flowmo.errors import FlowmoError
from flowmo.names import MODELS

JOBS, UNITS, RUNS = "jobs.csv", "units.csv", "runs.csv"
JOB_COLUMNS = ("benchmark", "rule", "stage", "threads", "s", "cpu_s", "max_rss_mb")
UNIT_COLUMNS = ("unit", "s", "what")
#: A measured run: when, what code and profile, on which machine, and its wall time from an empty ``results/``.
RUN_COLUMNS = ("date", "commit", "profile", "files", "cpu", "cpu_mhz", "cores", "torch_cpu_capability", "wall_s",
               "note")
#: The default profile's time allowance [min] from an empty ``results/`` on 2 cores of the reference run's
#: machine kind (the one place it is stated; the docs' blocks and ``flowmo estimate`` read it).
ALLOWANCE_MIN = 90
#: How many times each unit is timed (its median kept: a unit's first call pays one-off costs).
REPEATS = 3


class EstimateError(FlowmoError, ValueError):
    pass


def unit_names() -> list[str]:
    return [*(f"train_step:{m}" for m in MODELS), *(f"decision:{m}" for m in MODELS), "los_cell"]


def _median_time(fn, repeats: int = REPEATS) -> float:
    fn()  # warm-up: allocators, kernels, the ONNX export
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls)


def measure_units(cfg: dict, work: Path, log=print) -> dict[str, tuple[float, str]]:
    """Each unit of ``unit_names`` timed here at the profile ``cfg``'s sizes, on one torch thread (the rules'
    threads): {unit: (seconds, what it was)}. ``work``: a scratch folder (a small training split is written)."""
    import torch

    from flowmo.config import merge
    from flowmo.data import generate_dataset
    from flowmo.tools import stage_units as su

    torch.set_num_threads(1)
    small = merge(cfg, {"data": {"train_episodes": 4}})
    generate_dataset(small, "train", Path(work) / "train", log=lambda *a: None)
    out = {}
    for m in MODELS:
        r = su.unit_train_step(cfg, work, m, steps=REPEATS + 1)
        out[f"train_step:{m}"] = (r["wall_s"], r["unit"])
        log(f"  train_step:{m}: {r['wall_s']:.3f} s ({r['unit']})")
    for m in MODELS:
        r = su.unit_learned_job_decision(cfg, m, repeats=REPEATS)
        out[f"decision:{m}"] = (r["wall_s"], r["unit"])
        log(f"  decision:{m}: {r['wall_s']:.3f} s ({r['unit']})")
    from flowmo.plan.cell import run_cell

    wall = _median_time(lambda: run_cell(cfg, "pid_los", "twin", "square", "vortex", log=lambda *a: None))
    out["los_cell"] = (wall, f"pid_los/twin/square/vortex, {cfg['plan']['episodes']} episodes")
    log(f"  los_cell: {wall:.3f} s")
    return out


def _rows(path: Path, columns) -> list[dict]:
    from flowmo.io import read_csv_rows

    if not path.is_file():
        raise EstimateError(f"{path}: missing (`flowmo reference` writes it beside a reference's summaries)")
    header, rows = read_csv_rows(path, EstimateError)
    lacking = [c for c in columns if c not in header]
    if lacking:
        raise EstimateError(f"{path}: lacks the column(s) {', '.join(lacking)}")
    return rows


def _seconds(path, columns, key: str) -> dict[str, float]:
    """{row[key]: its seconds ``s``} of the table at ``path``."""
    out = {}
    for i, r in enumerate(_rows(Path(path), columns), 1):
        try:
            out[r[key]] = float(r["s"])
        except ValueError:
            raise EstimateError(f"{path}: row {i}: {r['s']!r} is not a number of seconds") from None
    return out


def read_units(path) -> dict[str, float]:
    """{unit: seconds} of a reference's ``units.csv``, every unit of ``unit_names`` with a positive time."""
    out = _seconds(path, UNIT_COLUMNS, "unit")
    missing = [u for u in unit_names() if not out.get(u, 0) > 0]
    if missing:
        raise EstimateError(f"{path}: no positive time for the unit(s) {', '.join(missing)}")
    return out


def read_jobs(path) -> dict[str, float]:
    """{benchmark path: seconds} of a reference's ``jobs.csv``."""
    return _seconds(path, JOB_COLUMNS, "benchmark")


def read_runs(path) -> list[dict]:
    return _rows(Path(path), RUN_COLUMNS)


def _model_of(benchmark: str) -> str | None:
    parts = Path(benchmark).with_suffix("").parts
    return next((p for p in parts if p in MODELS), None)


def scale_for(rule: str, benchmark: str, ratios: dict[str, float]) -> tuple[str, float]:
    """The unit whose ratio (here / reference) scales a job of ``rule`` (the module's description), and that ratio."""
    from flowmo.stages import STAGES

    model = _model_of(benchmark)
    stage = STAGES.get(rule)
    if rule == "train" and model:
        return f"train_step:{model}", ratios[f"train_step:{model}"]
    if rule in ("plan_cells_learned", "plan_cell_learned") and model:
        return f"decision:{model}", ratios[f"decision:{model}"]
    if stage is not None and stage.torch:
        steps = [ratios[f"train_step:{m}"] for m in MODELS]
        return "train_step (geometric mean)", math.exp(sum(map(math.log, steps)) / len(steps))
    return "los_cell", ratios["los_cell"]


def reference_wall(runs: list[dict], manifest: dict) -> float | None:
    """The reference run's measured wall time [s] (``reference_row``); None where runs.csv has no row of it."""
    row = reference_row(runs, manifest)
    return None if row is None else float(row["wall_s"])


def profile_files(manifest: dict) -> str:
    """The run's config files as runs.csv names them: in order, each once (Snakemake lists config/config.yaml, the
    workflow's own, again where the command names it too)."""
    return " + ".join(dict.fromkeys(manifest.get("profile", {}).get("files") or []))


def reference_row(runs: list[dict], manifest: dict) -> dict | None:
    """The row of ``runs.csv`` of the run whose manifest is ``manifest``: its commit, profile files and CPU
    clock; None where there is none."""
    repo, machine = manifest.get("repository", {}), manifest.get("machine", {})
    files = profile_files(manifest)
    return next((r for r in runs if r["commit"] and (repo.get("commit") or "").startswith(r["commit"])
                 and r["files"] == files and str(r["cpu_mhz"]) == str(machine.get("cpu_mhz"))), None)


def estimate(jobs, reference_jobs: dict[str, float], ref_units: dict[str, float], here: dict[str, float],
             cores: int, ref_wall: float | None, installs: bool = False) -> dict:
    """The projection: ``jobs`` (``flowmo.tools.time_split.workflow_jobs`` of the profile), each reference job's
    seconds scaled by its unit's ratio and scheduled on ``cores``; returns the projected wall [s], the same
    schedule of the reference's own job times beside its measured wall (``ref_wall``, where given: how near the
    schedule comes to a real run), the ratios, the job seconds per stage and the jobs the reference did not time
    (taken as their rule's mean, or 0 s). ``installs``: the profile installs a reference's models (``train.from``),
    so its training jobs are taken as 0 s (they copy a file, in seconds)."""
    from flowmo.tools.time_split import project

    ratios = {u: here[u] / ref_units[u] for u in unit_names()}
    by_rule: dict[str, list[float]] = {}
    for j in jobs:
        if j.benchmark in reference_jobs:
            by_rule.setdefault(j.rule, []).append(reference_jobs[j.benchmark])
    ref_s, new_s, per_stage, unmeasured = [], [], {}, []
    for j in jobs:
        if j.benchmark is None or (installs and j.rule == "train"):  # train.from: the training jobs copy a file
            s = 0.0
        elif j.benchmark in reference_jobs:
            s = reference_jobs[j.benchmark]
        else:
            unmeasured.append(j.benchmark)
            s = statistics.mean(by_rule[j.rule]) if by_rule.get(j.rule) else 0.0
        unit, ratio = scale_for(j.rule, j.benchmark or "", ratios) if s else ("", 1.0)
        ref_s.append(s)
        new_s.append(s * ratio)
        stage = per_stage.setdefault(j.stage or "(none)", [0.0, 0.0])
        stage[0] += s
        stage[1] += s * ratio
    ref_schedule, schedule = project(jobs, ref_s, cores), project(jobs, new_s, cores)
    return {"wall_s": schedule, "reference_schedule_s": ref_schedule, "reference_wall_s": ref_wall,
            "ratios": ratios, "per_stage": per_stage, "unmeasured": unmeasured}


def minutes(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 60} min {s % 60:02d} s"


def write_jobs(workdir, configfiles, dest) -> int:
    """``dest/jobs.csv``: each job of the run in ``workdir`` (its DAG for ``configfiles``) that its benchmark file
    timed; returns how many."""
    from flowmo.io import write_csv
    from flowmo.tools.time_split import measure, workflow_jobs

    jobs = workflow_jobs(configfiles, workdir)
    rows = [[j.benchmark, j.rule, j.stage, j.threads, f"{m['s']:.4f}", f"{m['cpu']:.2f}", f"{m['rss']:.1f}"]
            for j, m in zip(jobs, measure(jobs, workdir)) if m is not None]
    if not rows:
        raise EstimateError(f"{workdir}: no job of the run has a benchmark file (is it the run's folder?)")
    rows.sort(key=lambda r: r[0])
    write_csv(Path(dest) / JOBS, JOB_COLUMNS, rows)
    return len(rows)


def write_units(cfg: dict, dest, log=print) -> dict:
    """``dest/units.csv``: the units (``measure_units``) timed on this machine."""
    import tempfile

    from flowmo.io import write_csv

    with tempfile.TemporaryDirectory(prefix="flowmo-units-") as work:
        units = measure_units(cfg, Path(work), log)
    write_csv(Path(dest) / UNITS, UNIT_COLUMNS, [[u, f"{s:.5f}", what] for u, (s, what) in units.items()])
    return units


def parse_wall(text: str) -> float:
    """Seconds from ``H:MM:SS``, ``MM:SS`` or a number of seconds."""
    try:
        parts = [float(p) for p in str(text).split(":")]
    except ValueError:
        raise EstimateError(f"--wall {text!r}: not H:MM:SS, MM:SS or seconds") from None
    if len(parts) > 3 or any(p < 0 for p in parts):
        raise EstimateError(f"--wall {text!r}: not H:MM:SS, MM:SS or seconds")
    s = 0.0
    for p in parts:
        s = 60 * s + p
    return s


def record_run(path, manifest: dict, wall_s: float, date: str, note: str = "") -> list[dict]:
    """Add the run of ``manifest`` with its measured wall time to ``runs.csv`` at ``path`` (replacing the row of
    the same date, commit, profile and CPU clock); rows sorted by date; returns them."""
    from flowmo.io import write_csv

    path = Path(path)
    rows = read_runs(path) if path.is_file() else []
    m, r = manifest.get("machine", {}), manifest.get("repository", {})
    new = {"date": date, "commit": (r.get("commit") or "")[:12], "profile": manifest["profile"]["name"],
           "files": profile_files(manifest),
           "cpu": m.get("cpu") or "", "cpu_mhz": str(m.get("cpu_mhz") or ""), "cores": str(m.get("cores") or ""),
           "torch_cpu_capability": m.get("torch_cpu_capability") or "", "wall_s": f"{wall_s:.0f}", "note": note}
    key = ("date", "commit", "files", "cpu_mhz")
    rows = [x for x in rows if tuple(x[k] for k in key) != tuple(new[k] for k in key)] + [new]
    rows.sort(key=lambda x: (x["date"], x["commit"]))
    write_csv(path, RUN_COLUMNS, [[x[c] for c in RUN_COLUMNS] for x in rows])
    return rows
