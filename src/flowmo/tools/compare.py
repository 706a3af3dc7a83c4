"""A run beside a reference run: prediction, planning and claims, each value with both intervals, marked where
they do not overlap.

One run against another (a results tree, or the summaries ``--save`` or ``flowmo reference`` kept of one), and
those summaries kept:

    .venv/bin/flowmo compare reference/default results
    .venv/bin/flowmo compare --save runs/before results

The comparison reads four summary files of each folder (``flowmo.compare.REFERENCE_FILES``): ``manifest.json``
(the two runs' differences in commit, machine, versions and profile are printed first), ``eval/prediction.csv``
(each model's pos@h and heading@h [m, rad] with its bootstrap interval; ``--horizons``, default 1 20 60, are
shown, and every horizon is counted), ``plan/summary.csv`` (each method's success per boat, task and flow family
with its 95 % Wilson interval; Table 1's distance, energy and steps beside) and ``claims.csv`` (each claim's
effect with its 95 % interval and its verdict, and both runs' two claims lines). A value whose two intervals do
not overlap is marked ``*``; ``--marked`` prints only those. A reference is those four files, the run's other
summaries and its models (``flowmo.compare.REFERENCE_EXTRA``), copied by ``--save`` into the folder it names,
under their ``results/`` paths (``flowmo reference`` also keeps the run's job times and this machine's unit
times, for ``flowmo estimate``). It says how many of the code files the reference's manifest hashed (src,
workflow, config) differ from this checkout's. Two
whole ``results/`` folders compare the same way (a change whose effect is the question, before and after); a
folder that holds ``plan/episodes.csv`` adds the exact McNemar test of each learned method against FlowMo-WM on
the same episodes.

It ends with the tolerance's verdict, each value outside it named. The tolerance: on one machine kind (the
manifests' CPU model, clock, vector flags and torch's kernel level agree), each of the run's values must be the
reference's, as the CSV writes it (one kind trains the same models and everything after training is deterministic
given them, so a value that moved at all, even inside its interval, is a different run), and so must each of the
reference's other files and models, byte for byte (the manifest and the two pages aside, which name the commit);
across kinds, where the float32 kernels differ and the models with them, each value's 95 % interval must overlap
the reference's. The
values: every model's error at every horizon, every method's success per boat, task and flow family, every
claim's effect.

Exit status 0 when every value is within the tolerance (or with ``--save``); 1 when any is outside it; 2, naming
the file, when a summary is missing or malformed.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("reference", type=Path, help="the reference: a folder --save wrote, or a whole results/ folder; "
                                                 "with --save, where to write it")
    ap.add_argument("run", type=Path, help="the run's results/ folder")
    ap.add_argument("--save", action="store_true", help="copy the run's summaries into REFERENCE instead")
    ap.add_argument("--horizons", type=int, nargs="+", default=[1, 20, 60], help="prediction horizons shown")
    ap.add_argument("--marked", action="store_true", help="only the values whose intervals do not overlap")


def main(args) -> int:
    from flowmo.compare import code_lines, compare, mcnemar_lines, read_run, save_reference, tolerance_lines

    if args.save:
        for rel, size in save_reference(args.run, args.reference):
            print(f"{args.reference / rel}: {size} bytes, from {args.run / rel}")
        return 0
    ref, run = read_run(args.reference), read_run(args.run)
    print("\n".join(compare(ref, run, tuple(args.horizons), args.marked)))
    for root in (args.reference, args.run):
        lines = mcnemar_lines(root)
        if lines:
            print("\n" + "\n".join(lines))
    print("\n" + "\n".join(code_lines(ref)))
    lines, outside = tolerance_lines(ref, run)
    print("\n" + "\n".join(lines))
    return 1 if outside else 0
