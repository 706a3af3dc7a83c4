"""Where a workflow run's time went: job time summed per stage, from Snakemake's ``benchmark:`` files (by hand).

Reads every ``results/benchmarks/**/*.tsv`` (one per job: seconds, peak RSS, CPU time) and prints, per
stage, the jobs, their summed wall seconds and CPU seconds, the longest job and the largest peak memory.
Planning cells are split into the LOS and the learned ones. Job time is not wall time: the workflow runs
up to ``--cores`` jobs at once.

    .venv/bin/python benchmarks/time_split.py [results/benchmarks]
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


def main():
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/benchmarks")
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


if __name__ == "__main__":
    main()
