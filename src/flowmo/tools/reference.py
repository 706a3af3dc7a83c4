"""Rebuild a reference from a finished run, in one command (about a minute beyond the copy):

    .venv/bin/flowmo reference results reference/default --wall 70:12

It copies the run's summaries, its two pages and its models into the reference (``flowmo.compare.save_reference``;
the manifest records each model's sha256), makes the reference's results page afresh from them (``flowmo.summary``,
as this checkout writes it), writes ``jobs.csv`` (each job's measured time, from its benchmark
file) and ``units.csv`` (the units ``flowmo estimate`` scales by, timed on this machine, which must be the run's
kind), and with ``--wall`` adds the run's measured wall time from an empty ``results/`` to the ``runs.csv``
beside the reference (``--record-only``: that alone, for a run that is not to be the reference, such as one from
the reference's models). Run it on the machine that made the run, with nothing else running.
"""

from __future__ import annotations

import argparse
import datetime
from pathlib import Path


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("run", type=Path, help="the run's results/ folder")
    ap.add_argument("reference", type=Path, help="the reference folder to (re)write, e.g. reference/default")
    ap.add_argument("--wall", help="the run's wall time from an empty results/ (H:MM:SS, MM:SS or seconds), "
                                   "added to runs.csv beside the reference")
    ap.add_argument("--date", default=None, help="the run's date for runs.csv (default: today, UTC)")
    ap.add_argument("--note", default="", help="a note for runs.csv")
    ap.add_argument("--record-only", action="store_true", help="only add the run's --wall to runs.csv beside "
                                                               "REFERENCE (a run that is not to be the reference)")


def main(args) -> int:
    from flowmo.compare import CompareError, save_reference
    from flowmo.config import REPO_ROOT, load
    from flowmo.estimate import RUNS, parse_wall, record_run, write_jobs, write_units
    from flowmo.manifest import machine
    from flowmo.results import read_manifest
    from flowmo.summary import write_summary

    wall = parse_wall(args.wall) if args.wall else None
    date = args.date or datetime.datetime.now(datetime.UTC).date().isoformat()
    manifest = read_manifest(args.run)
    if args.record_only:
        if wall is None:
            raise CompareError("--record-only needs the run's --wall")
        rows = record_run(args.reference.parent / RUNS, manifest, wall, date, args.note)
        print(f"{args.reference.parent / RUNS}: {len(rows)} measured runs")
        return 0
    ran_on, here = manifest["machine"], machine()
    differs = [k for k in ("cpu", "cpu_mhz", "torch_cpu_capability", "vector_flags") if ran_on.get(k) != here[k]]
    if differs:
        raise CompareError(f"{args.run}: made on another kind of machine ({', '.join(differs)} differ); the unit "
                           f"times must be this run's machine's: rebuild the reference there")
    for rel, size in save_reference(args.run, args.reference):
        print(f"{args.reference / rel}: {size} bytes")
    print(write_summary(args.reference / "summary.md", args.reference))  # the page, as this checkout makes it
    files = [str(REPO_ROOT / f) for f in manifest["profile"]["files"]]
    n = write_jobs(args.run.resolve().parent, files, args.reference)
    print(f"{args.reference / 'jobs.csv'}: {n} jobs' times")
    write_units(load(files), args.reference)
    print(f"{args.reference / 'units.csv'}: this machine's unit times")
    if wall is not None:
        rows = record_run(args.reference.parent / RUNS, manifest, wall, date, args.note)
        print(f"{args.reference.parent / RUNS}: {len(rows)} measured runs")
    return 0
