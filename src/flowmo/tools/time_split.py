"""Where a workflow run's time went: job time per stage and rule, from the workflow's own DAG and each job's
``benchmark:`` file; and the run's wall time projected on more cores.

    .venv/bin/flowmo time-split                              # the run in this folder, its profile from its manifest
    .venv/bin/flowmo time-split --cores 2 4 8                # also its wall time projected on 2, 4 and 8 cores
    .venv/bin/flowmo time-split --configfile config/config.yaml config/test.yaml --workdir /tmp/run

Snakemake builds the DAG of the run's profile (every job, as from an empty ``results/``): each job's rule, its
stage (the ``workflow/rules/<stage>.smk`` that defines the rule), its threads and priority as the rule declares
them, its benchmark file, and the jobs whose outputs it reads. Nothing here is a table of rules: a new rule is
counted, under its own file's stage, the day it is added. The profile is the run's own (``results/manifest.json``
names its config files) unless ``--configfile`` gives it.

Per rule, and per stage, it prints the jobs measured (of those in the DAG), their summed wall and CPU seconds, the
longest job and the largest peak memory. Job time is not wall time: the workflow runs up to ``--cores`` jobs at
once. A benchmark file of no job of this DAG (another profile's, or a rule since renamed) is counted apart.

With ``--cores``, it projects the wall time on that many cores: a list schedule of every job at its measured time
and its rule's threads (scaled down to the cores, as Snakemake scales them), the higher priority first (the
trainings), then the DAG's order, each job started once the jobs it reads have ended. At the measured core count it
should come out near the measured wall time, which checks the model. It assumes a job takes as long beside more
jobs as it took beside one other (true of the 1-thread jobs while the cores are not shared with anything else),
and omits the scheduler's own gaps.
"""

from __future__ import annotations

import argparse
import csv
import json
from dataclasses import dataclass
from pathlib import Path

from flowmo.errors import FlowmoError

#: Where the threads and priorities are read from: the DAG of a run with this many cores, enough that no rule's
#: declared threads are scaled down (the projection scales them to its own cores).
DAG_CORES = 1024


class TimeSplitError(FlowmoError, ValueError):
    pass


@dataclass(frozen=True)
class Job:
    """One job of the workflow's DAG: its rule, the ``.smk`` file's stage, threads, priority, benchmark file
    (relative to the run's folder; None for a rule without one, such as ``all``), and the indices of the jobs whose
    outputs it reads."""

    rule: str
    stage: str
    threads: int
    priority: int
    benchmark: str | None
    needs: tuple[int, ...] = ()


def workflow_jobs(configfiles, workdir=".", snakefile=None) -> list[Job]:
    """Every job of the workflow's DAG for ``configfiles`` (merged in order), as from an empty ``results/``."""
    from snakemake.api import SnakemakeApi
    from snakemake.settings.types import ConfigSettings, DAGSettings, OutputSettings, ResourceSettings

    from flowmo.config import REPO_ROOT

    snakefile = Path(snakefile or REPO_ROOT / "workflow" / "Snakefile").resolve()
    with SnakemakeApi(OutputSettings(quiet={"all"})) as api:
        wf = api.workflow(snakefile=snakefile, workdir=Path(workdir).resolve(),
                          resource_settings=ResourceSettings(cores=DAG_CORES),
                          config_settings=ConfigSettings(configfiles=[Path(p).resolve() for p in configfiles]))
        settings = DAGSettings(forceall=True)
        wf.dag(settings)  # checks the settings against the workflow
        workflow = wf._workflow
        workflow.dag_settings = settings
        workflow._prepare_dag(forceall=True, ignore_incomplete=True, lock_warn_only=True)
        workflow._build_dag()
        dag = workflow.dag
        jobs = sorted(dag.jobs, key=lambda j: (j.rule.name, str(j.benchmark or ""), str(j.output)))
        index = {job: i for i, job in enumerate(jobs)}
        return [Job(rule=job.rule.name, stage=Path(job.rule.snakefile).stem if job.rule.snakefile else "",
                    threads=int(job.threads),
                    priority=int(job.rule.expand_priority(job.wildcards_dict, job.input, job.attempt)),
                    benchmark=str(job.benchmark) if job.benchmark else None,
                    needs=tuple(sorted(index[d] for d in dag.dependencies[job])))
                for job in jobs]


def _number(text) -> float:
    """A benchmark column's value; 0 where Snakemake could not measure it (NA)."""
    return float(text) if text not in (None, "", "NA") else 0.0


def read_benchmark(path: Path) -> dict | None:
    """A job's benchmark file as seconds, CPU seconds and peak RSS [MB] (its last row: Snakemake's repeats); None
    where the file is missing or holds no row."""
    if not path.is_file():
        return None
    with path.open() as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    if not rows:
        return None
    row = rows[-1]
    try:
        return {"s": float(row["s"]), "cpu": _number(row.get("cpu_time")), "rss": _number(row.get("max_rss"))}
    except (KeyError, ValueError) as e:
        raise TimeSplitError(f"{path}: not a Snakemake benchmark file ({e})") from None


def measure(jobs: list[Job], workdir=".") -> list[dict | None]:
    """Each job's benchmark values (``read_benchmark``), in the order of ``jobs``."""
    root = Path(workdir)
    return [read_benchmark(root / j.benchmark) if j.benchmark else None for j in jobs]


def _summed(pairs) -> dict:
    out = {"jobs": 0, "measured": 0, "s": 0.0, "cpu": 0.0, "max_s": 0.0, "rss": 0.0, "threads": set()}
    for job, m in pairs:
        out["jobs"] += 1
        out["threads"].add(job.threads)
        if m is not None:
            out["measured"] += 1
            out["s"] += m["s"]
            out["cpu"] += m["cpu"]
            out["max_s"] = max(out["max_s"], m["s"])
            out["rss"] = max(out["rss"], m["rss"])
    return out


def split(jobs: list[Job], measured: list[dict | None]) -> dict[tuple[str, str], dict]:
    """The jobs summed per (stage, rule), for the rules that have a benchmark file; ``(stage, "")`` sums a stage."""
    with_file = [(j, m) for j, m in zip(jobs, measured) if j.benchmark]
    out = {}
    for stage in sorted({j.stage for j, _ in with_file}):
        for rule in sorted({j.rule for j, _ in with_file if j.stage == stage}):
            out[(stage, rule)] = _summed((j, m) for j, m in with_file if j.rule == rule)
        out[(stage, "")] = _summed((j, m) for j, m in with_file if j.stage == stage)
    return out


def strays(jobs: list[Job], workdir=".") -> list[Path]:
    """Benchmark files below the run's benchmark folders that no job of the DAG writes."""
    root = Path(workdir)
    known = {Path(j.benchmark) for j in jobs if j.benchmark}
    folders = {path.parts[0] for path in known}  # results/ (results/seeds/<s>/ lies below it)
    found = set()
    for folder in folders:
        found |= {p.relative_to(root) for p in (root / folder).rglob("benchmarks/**/*.tsv")}
    return sorted(found - known)


def project(jobs: list[Job], seconds: list[float], cores: int) -> float:
    """The wall seconds of a list schedule of ``jobs`` taking ``seconds`` each on ``cores`` (the module's
    description): the higher priority first, then the DAG's order (a job after those it reads)."""
    level = [0] * len(jobs)
    for i in _topological(jobs):
        level[i] = 1 + max((level[k] for k in jobs[i].needs), default=-1)
    order = sorted(range(len(jobs)), key=lambda i: (-jobs[i].priority, level[i], i))
    threads = [max(1, min(j.threads, cores)) for j in jobs]
    end, running, now, free = {}, [], 0.0, cores
    waiting = list(order)
    while waiting or running:
        for i in list(waiting):
            if all(k in end for k in jobs[i].needs) and threads[i] <= free:
                waiting.remove(i)
                running.append((now + seconds[i], i))
                free -= threads[i]
        if not running:
            raise TimeSplitError("a job waits for one that never runs: the DAG has a cycle")
        running.sort()
        now, i = running.pop(0)
        end[i] = now
        free += threads[i]
    return now


def _topological(jobs: list[Job]) -> list[int]:
    """The jobs' indices, each after those it reads; a cycle is refused."""
    done, order = set(), []
    for start in range(len(jobs)):
        path, stack = {start}, [(start, iter(jobs[start].needs))]
        while stack and start not in done:
            node, it = stack[-1]
            nxt = next((k for k in it if k not in done), None)
            if nxt is None:
                stack.pop()
                path.discard(node)
                done.add(node)
                order.append(node)
            elif nxt in path:
                raise TimeSplitError(f"the DAG has a cycle through {jobs[nxt].rule}")
            else:
                path.add(nxt)
                stack.append((nxt, iter(jobs[nxt].needs)))
    return order


def report(jobs: list[Job], measured: list[dict | None], stray: list[Path] = (), cores=()) -> str:
    """The per-stage and per-rule table, the stray files and the projections, as text."""
    rows = split(jobs, measured)
    total = sum(r["s"] for (stage, rule), r in rows.items() if not rule) or 1.0
    head = (f"{'stage':10s} {'rule':24s} {'jobs':>9s} {'threads':>7s} {'job time':>10s} {'share':>6s} "
            f"{'CPU time':>10s} {'longest':>9s} {'peak RSS':>9s}")
    lines = [head]
    for (stage, rule), r in rows.items():
        threads = "/".join(str(t) for t in sorted(r["threads"]))
        name = rule or "(all its rules)"
        lines.append(f"{stage:10s} {name:24s} {r['measured']:4d}/{r['jobs']:<4d} {threads:>7s} "
                     f"{r['s'] / 60:8.1f} m {100 * r['s'] / total:5.1f}% {r['cpu'] / 60:8.1f} m "
                     f"{r['max_s']:8.1f}s {r['rss']:6.0f} MB")
        if not rule:
            lines.append("")
    measured_jobs = sum(m is not None for m in measured)
    with_file = sum(1 for j in jobs if j.benchmark)
    lines.append(f"{'all':35s} {measured_jobs:4d}/{with_file:<4d} {'':7s} {total / 60:8.1f} m")
    no_file = sorted({j.rule for j in jobs if not j.benchmark})
    if no_file:
        lines.append(f"rules without a benchmark file (not counted): {', '.join(no_file)}")
    if stray:
        lines.append(f"{len(stray)} benchmark file(s) of no job of this DAG (not counted), e.g. {stray[0]}")
    if cores:
        if measured_jobs < with_file:
            lines.append(f"projection: {with_file - measured_jobs} job(s) not measured, taken as 0 s")
        seconds = [m["s"] if m else 0.0 for m in measured]
        for n in cores:
            lines.append(f"projected wall time on {n} cores: {project(jobs, seconds, n) / 60:.1f} min")
    return "\n".join(lines)


def run_profile(workdir) -> list[str]:
    """The config files of the run in ``workdir``, from its manifest (``results/manifest.json``)."""
    path = Path(workdir) / "results" / "manifest.json"
    if not path.is_file():
        raise TimeSplitError(f"{path} is missing (the workflow's manifest names the run's profile); "
                             f"give the profile with --configfile")
    try:
        files = json.loads(path.read_text())["profile"]["files"]
    except (ValueError, KeyError, TypeError) as e:
        raise TimeSplitError(f"{path}: no profile files in the manifest ({e})") from None
    from flowmo.config import REPO_ROOT

    return [f if Path(f).is_absolute() else str(REPO_ROOT / f) for f in files]


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--workdir", type=Path, default=Path("."), help="the run's folder, which holds results/ "
                                                                    "(default: here)")
    ap.add_argument("--configfile", nargs="+", help="the run's profiles, merged in order (default: those its "
                                                    "manifest names)")
    ap.add_argument("--cores", type=int, nargs="+", default=[], help="project the wall time on these core counts")


def main(args) -> int:
    configfiles = args.configfile or run_profile(args.workdir)
    jobs = workflow_jobs(configfiles, args.workdir)
    print(f"profile: {' + '.join(configfiles)}; {len(jobs)} jobs in the DAG")
    print(report(jobs, measure(jobs, args.workdir), strays(jobs, args.workdir), args.cores))
    return 0
