"""Every stage of the paper profile once, at the paper's sizes, on this machine: wall time and peak memory (by hand).

Runs one unit of each stage (``flowmo.tools.stage_units``) in a process of its own, so that each row's peak memory
(process RSS; on CUDA also ``torch.cuda.max_memory_allocated``) is that unit's alone:

* data generation of the full training and test splits (2,400 and 480 episodes);
* one training step of each model at batch 256 and 160 px (``train.micro_batch: auto`` picks its
  micro-batches from the memory available, ``flowmo.memory``);
* one evaluation chunk (``eval.batch`` windows) of each model;
* one probe fit at the paper's 16,384 windows;
* one planning decision of each model for a cell's 50 episodes at 512 x 45 x 4;
* one LOS cell (50 episodes);

and projects each stage's wall time from its unit (``units`` per stage, in one process at a time). The
tables and figures are not a unit of this kind: their inputs are the 640 cells' summaries in every
profile, so their time is the default run's (``flowmo time-split``). Prints a Markdown table and, with
``--json``, writes every row.

    .venv/bin/python studies/paper_scale/paper_scale.py --json results/paper_scale.json
    .venv/bin/python studies/paper_scale/paper_scale.py --only train-rssm --threads 2
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flowmo.config import REPO_ROOT

UNITS = ("data-train", "data-test", *(f"train-{m}" for m in ("flowmo", "lewm", "rssm", "tdmpc2")),
         *(f"eval-{m}" for m in ("flowmo", "lewm", "rssm", "tdmpc2")), "probe",
         *(f"plan-{m}" for m in ("flowmo", "lewm", "rssm", "tdmpc2")), "los")


def child(unit: str, data: Path, profiles: list[str], tiny: bool, device: str) -> dict:
    """Run one unit in this process and return its row."""
    from flowmo.tools import stage_units as su

    cfg = su.load_profile(*profiles, tiny=tiny)
    kind, _, name = unit.partition("-")
    if kind == "data":
        row = su.unit_data(cfg, data, name)
    elif kind == "train":
        row = su.unit_train_step(cfg, data, name, device)
    elif kind == "eval":
        row = su.unit_eval_chunk(cfg, data, name, device)
    elif kind == "probe":
        row = su.unit_probe_fit(cfg, data)
    elif kind == "plan":
        row = su.unit_planning_decision(cfg, name, device)
    elif kind == "los":
        row = su.unit_los_cell(cfg)
    else:
        raise SystemExit(f"unknown unit {unit!r}; expected one of {UNITS}")
    return {"unit_name": unit, **row, **su.peak_gb(device)}


def run_child(unit, data, args) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", unit, "--data", str(data),
           "--threads", str(args.threads), "--device", args.device, *sum((["--profile", p] for p in args.profile), [])]
    if args.tiny:
        cmd.append("--tiny")
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        return {"unit_name": unit, "error": (proc.stderr or proc.stdout).strip().splitlines()[-1:],
                "rc": proc.returncode, "process_s": time.perf_counter() - t0}
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["process_s"] = time.perf_counter() - t0
    return row


def hms(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def table(rows: list[dict]) -> str:
    out = ["| unit | measured | wall | peak RSS | CUDA peak | units in the stage | stage, projected |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['unit_name']} | failed: {' '.join(r['error'])} | | | | | |")
            continue
        cuda = f"{r['cuda_peak_gb']:.1f} GB" if "cuda_peak_gb" in r else "-"
        units = r["units"]
        how = "full size" if units == 1 else f"one of {units:,}"
        out.append(f"| {r['unit']} | {how} | {r['wall_s']:.2f} s | {r['peak_rss_gb']:.1f} GB | {cuda} | {units:,} | "
                   f"{hms(r['wall_s'] * units)} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", action="append", default=None, help="profiles over config/config.yaml "
                    "(default: config/paper.yaml)")
    ap.add_argument("--only", action="append", choices=UNITS, help="these units only (the data is generated "
                    "when a unit needs it)")
    ap.add_argument("--data", help="folder holding train/ and test/ of the profile (default: generated in a "
                    "temporary folder)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu", help="cpu or cuda")
    ap.add_argument("--tiny", action="store_true", help="tiny sizes (a check of this script)")
    ap.add_argument("--json", help="write the rows here")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.profile = args.profile if args.profile is not None else [str(REPO_ROOT / "config" / "paper.yaml")]
    import torch

    torch.set_num_threads(args.threads)
    if args.child:
        print(json.dumps(child(args.child, Path(args.data), args.profile, args.tiny, args.device)))
        return
    units = args.only or list(UNITS)
    with tempfile.TemporaryDirectory(prefix="paper_scale-") as tmp:
        data = Path(args.data) if args.data else Path(tmp)
        rows = []
        need_data = not args.data and any(not u.startswith(("data-", "los")) for u in units)
        for split in ("train", "test"):
            unit = f"data-{split}"
            if unit in units or (need_data and not (data / split).exists()):
                rows.append(run_child(unit, data, args))
                print(f"{unit}: {rows[-1].get('wall_s', rows[-1].get('error'))}", flush=True)
        for unit in units:
            if unit.startswith("data-"):
                continue
            rows.append(run_child(unit, data, args))
            print(f"{unit}: {rows[-1].get('wall_s', rows[-1].get('error'))}", flush=True)
    rows = [r for r in rows if r["unit_name"] in units or "error" in r]
    print(table(rows))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    if any("error" in r for r in rows):
        sys.exit(1)


if __name__ == "__main__":
    main()
