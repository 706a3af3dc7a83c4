"""Where a workflow run's time went: job time summed per stage, from Snakemake's ``benchmark:`` files (by hand).

Reads every ``results/benchmarks/**/*.tsv`` (one per job: seconds, peak RSS, CPU time) and prints, per
stage, the jobs, their summed wall seconds and CPU seconds, the longest job and the largest peak memory.
Planning cells are split into the LOS and the learned ones. Job time is not wall time: the workflow runs
up to ``--cores`` jobs at once.

    .venv/bin/python benchmarks/time_split.py [results/benchmarks] [--cores 2 4 8]

With ``--cores``, it also projects the run's wall time on that many cores from the same job times: a list
schedule of every job at its measured time and its rule's threads, trainings first (their ``priority``), each
job started once the jobs whose outputs it reads have ended (the stages' order: data, then a model's training,
then its evaluation and learned cells; the LOS cells need nothing; the summaries, tables, figures, numbers and
claims need everything before them). At the measured core count it should come out near the measured wall time,
which checks the model. The projection assumes a job takes as long beside more jobs as it took beside one other
(true of the 1-thread jobs while the cores are not shared with anything else) and omits the scheduler's own gaps.
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

from flowmo.names import LOS_METHODS


def stage_of(rel: Path) -> str:
    """The stage of a benchmark file from its path below the benchmarks folder."""
    parts = rel.parts
    if parts[0] == "plan" and len(parts) > 2:
        return "planning, LOS cells" if parts[1] in LOS_METHODS else "planning, learned cells"
    if len(parts) == 1:
        return rel.stem
    return parts[0] if parts[0] != "plan" else f"plan/{rel.stem}"


def _number(text) -> float:
    """A benchmark column's value; 0 where Snakemake could not measure it (NA)."""
    return float(text) if text not in (None, "", "NA") else 0.0


#: Each rule's ``threads:`` (workflow/rules/*.smk) by the stage a benchmark file belongs to; 1 where not listed.
THREADS = {"evaluate": 2, "ablation": 2, "probes": 2}
#: The order of the stages' levels: a job starts once every job of an earlier level that it reads has ended.
LEVELS = ("generate_dataset", "count_params", "planning, LOS cells", "train", "evaluate", "ablation", "probes",
          "planning, learned cells")


def jobs_of(root: Path) -> list[dict]:
    """Every job of a run's benchmark files: its path below ``root``, stage, seconds and threads."""
    jobs = []
    for f in sorted(root.rglob("*.tsv")):
        with f.open() as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        if rows:
            rel = f.relative_to(root)
            stage = stage_of(rel)
            jobs.append({"rel": rel, "stage": stage, "s": float(rows[-1]["s"]),
                         "threads": THREADS.get(rel.parts[0], 1)})
    return jobs


def _needs(job: dict, jobs: list[dict]) -> list[int]:
    """The indices of the jobs ``job`` waits for (see the module's description)."""
    stage, rel = job["stage"], job["rel"]

    def where(pred):
        return [i for i, j in enumerate(jobs) if pred(j)]

    if stage in ("generate_dataset", "count_params", "planning, LOS cells"):
        return []
    if stage == "train":
        return where(lambda j: j["stage"] == "generate_dataset")
    if stage == "evaluate":
        return where(lambda j: j["stage"] == "generate_dataset" or (j["stage"] == "train" and j["rel"].stem ==
                                                                     rel.stem))
    if stage in ("ablation", "probes"):
        return where(lambda j: j["stage"] in ("generate_dataset", "train"))
    if stage == "planning, learned cells":
        return where(lambda j: j["stage"] == "train" and j["rel"].stem == rel.parts[1])
    return where(lambda j: j["stage"] in LEVELS)  # summaries, tables, figures, numbers, claims, paper


def project(jobs: list[dict], cores: int) -> float:
    """The wall seconds of a list schedule of ``jobs`` on ``cores`` (see the module's description)."""
    needs = [set(_needs(j, jobs)) for j in jobs]
    rank = [(0 if j["stage"] == "train" else 1, LEVELS.index(j["stage"]) if j["stage"] in LEVELS else len(LEVELS),
             str(j["rel"])) for j in jobs]
    order = sorted(range(len(jobs)), key=lambda i: rank[i])
    threads = [min(j["threads"], cores) for j in jobs]  # as Snakemake scales a rule's threads down to --cores
    end, running, now, free = {}, [], 0.0, cores
    waiting = list(order)
    while waiting or running:
        for i in list(waiting):
            if needs[i] <= end.keys() and threads[i] <= free:
                waiting.remove(i)
                running.append((now + jobs[i]["s"], i))
                free -= threads[i]
        if not running:
            raise ValueError("a job waits for one that never runs: the benchmark files are incomplete")
        running.sort()
        now, i = running.pop(0)
        end[i] = now
        free += threads[i]
    return now


def main():
    args = [a for a in sys.argv[1:]]
    cores = []
    if "--cores" in args:
        k = args.index("--cores")
        cores = [int(c) for c in args[k + 1:]]
        args = args[:k]
    root = Path(args[0] if args else "results/benchmarks")
    stages = defaultdict(lambda: {"jobs": 0, "s": 0.0, "cpu": 0.0, "max_s": 0.0, "rss": 0.0})
    for f in sorted(root.rglob("*.tsv")):
        with f.open() as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        if not rows:
            continue
        r = rows[-1]
        st = stages[stage_of(f.relative_to(root))]
        st["jobs"] += 1
        st["s"] += float(r["s"])
        st["cpu"] += _number(r.get("cpu_time"))
        st["max_s"] = max(st["max_s"], float(r["s"]))
        st["rss"] = max(st["rss"], _number(r.get("max_rss")))
    total = sum(st["s"] for st in stages.values())
    print(f"{'stage':28s} {'jobs':>5s} {'job time':>10s} {'share':>6s} {'CPU time':>10s} {'longest':>9s} "
          f"{'peak RSS':>9s}")
    for name, st in sorted(stages.items(), key=lambda kv: -kv[1]["s"]):
        print(f"{name:28s} {st['jobs']:5d} {st['s'] / 60:8.1f} m {100 * st['s'] / total:5.1f}% "
              f"{st['cpu'] / 60:8.1f} m {st['max_s']:8.1f}s {st['rss']:7.0f} MB")
    print(f"{'all':28s} {sum(st['jobs'] for st in stages.values()):5d} {total / 60:8.1f} m")
    if cores:
        jobs = jobs_of(root)
        for n in cores:
            print(f"projected wall time on {n} cores: {project(jobs, n) / 60:.1f} min")


if __name__ == "__main__":
    main()
