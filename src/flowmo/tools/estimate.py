"""The default run's wall time on this machine, projected before running it (about a minute on 2 cores).

    .venv/bin/flowmo estimate                                   # the default, against reference/default
    .venv/bin/flowmo estimate --cores 4
    .venv/bin/flowmo estimate --configfile config/config.yaml config/seeds.yaml

It times a few units of the work here (one training step of each model, a few planning decisions of each learned
method at the grouped job's batch, one LOS cell; ``flowmo.estimate``), divides each by the same unit timed on the
reference's machine (``reference/default/units.csv``), scales each of the reference run's measured jobs
(``jobs.csv``) by its kind's ratio, and schedules them as the workflow would on ``--cores``: the projection.
Beside it, the same schedule of the reference's own job times and its measured wall time (``reference/runs.csv``).
A profile other
than the reference's is projected from the reference's job times where its jobs are the reference's, and from
its rule's mean where they are new (a seed's copies of the default's jobs, say); it says how many those are.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--reference", type=Path, default=None, help="the reference whose job times are scaled "
                                                                 "(default: reference/default)")
    ap.add_argument("--configfile", nargs="+", help="the profile to project, merged in order (default: the "
                                                    "reference's)")
    ap.add_argument("--cores", type=int, default=2, help="the cores the run will have (default 2)")


def main(args) -> int:
    from flowmo.config import REPO_ROOT, load
    from flowmo.estimate import (
        ALLOWANCE_MIN,
        JOBS,
        RUNS,
        UNITS,
        estimate,
        measure_units,
        minutes,
        read_jobs,
        read_runs,
        read_units,
        reference_wall,
        unit_names,
    )
    from flowmo.manifest import header_lines, machine
    from flowmo.results import read_manifest
    from flowmo.tools.time_split import workflow_jobs

    ref = args.reference or REPO_ROOT / "reference" / "default"
    manifest = read_manifest(ref)
    ref_jobs, ref_units = read_jobs(ref / JOBS), read_units(ref / UNITS)
    runs = ref.parent / RUNS
    ref_wall = reference_wall(read_runs(runs), manifest) if runs.is_file() else None
    files = args.configfile or [str(REPO_ROOT / f) for f in manifest["profile"]["files"]]
    cfg = load(files)
    print("the reference run:", *header_lines(manifest)[:3], sep="\n  ")
    here = machine()
    print(f"this machine: {here['cpu']}, {here['cpu_mhz']} MHz, {here['cores']} cores, "
          f"{here['torch_cpu_capability']}")
    print("timing the units here, one torch thread:")
    with tempfile.TemporaryDirectory(prefix="flowmo-estimate-") as work:
        units = measure_units(cfg, Path(work))
        jobs = workflow_jobs(files, work)
    installs = bool(cfg["train"]["from"])
    got = estimate(jobs, ref_jobs, ref_units, {u: s for u, (s, _) in units.items()}, args.cores, ref_wall, installs)
    if installs:
        print(f"train.from: {cfg['train']['from']}: the training jobs install its models, taken as 0 s")
    print(f"\n{'unit':24s} {'here':>9s} {'reference':>10s} {'ratio':>6s}")
    for u in unit_names():
        print(f"{u:24s} {units[u][0]:8.3f}s {ref_units[u]:9.3f}s {got['ratios'][u]:6.2f}")
    print(f"\n{'stage':12s} {'reference job-min':>18s} {'projected here':>15s}")
    for stage, (a, b) in sorted(got["per_stage"].items(), key=lambda kv: -kv[1][1]):
        print(f"{stage:12s} {a / 60:18.1f} {b / 60:15.1f}")
    if got["unmeasured"]:
        print(f"\n{len(got['unmeasured'])} job(s) of this profile the reference did not time, each taken as its "
              f"rule's mean there, e.g. {got['unmeasured'][0]}")
    print(f"\nprofile: {' + '.join(files)}; {len(jobs)} jobs")
    print(f"the reference's own job times, scheduled the same way: {minutes(got['reference_schedule_s'])}; "
          + (f"its run measured {minutes(ref_wall)} from an empty results/" if ref_wall else
             f"its measured wall time is not in {runs}"))
    print(f"projected wall time here on {args.cores} cores: {minutes(got['wall_s'])}")
    if args.cores == 2 and not args.configfile:
        verdict = "within" if got["wall_s"] <= 60 * ALLOWANCE_MIN else "beyond"
        print(f"the default's allowance is {ALLOWANCE_MIN} min on the reference's machine kind; this projection is "
              f"{verdict} it")
    return 0
