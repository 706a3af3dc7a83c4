"""The device check: on one GPU, in at most 8 minutes, what the paper profile will cost there. Writes one JSON
summary (default: $OUT/device_check.json, else results/device_check.json).

    .venv/bin/flowmo device-check                    # on the GPU
    .venv/bin/flowmo device-check --cpu --tiny       # a check of the check on the CPU (about a minute; in the suite)
    PYTHONPATH=src python3 -m flowmo device-check    # on a GPU machine's stock Python, with no install

It needs only Python 3.11+ with PyTorch, numpy, PyYAML, scikit-learn and tqdm, as a GPU machine's stock image has
them: no network, no Snakemake, no install (the package is read from src/).

Steps, each timed and recorded in the summary (a step that fails is recorded with its error and the rest
go on; the exit status is 1 if any failed):

1. the device tests, ``tests/test_cuda.py`` (on ``--cpu``, with ``FLOWMO_CHECK_DEVICE=cpu``);
2. each model's training samples/s at the profile's batch and image size, with peak memory, in fp32 and
   in bf16 (``train.precision``), micro-batches from ``train.micro_batch: auto``;
3. the fidelity check: FlowMo-WM's first 200 training steps (``flowmo.train.train``) in fp32 and in
   bf16, the two logged loss curves side by side and their largest relative gap;
4. repeatability: FlowMo-WM's first 20 fp32 steps twice from the same seed, and what differs (on CUDA,
   non-deterministic kernels; on the CPU nothing);
5. evaluation windows/s of each model;
6. planning decisions/s of each model for a cell's 50 episodes at 512 x 45 x 4;
7. the projected wall time of every stage of the paper profile on this device, from 2, 5, 6 and the measured
   data generation (the LOS cells and the simulator run on the CPU: their time is measured here too);
8. how many of the paper-size trainings fit on this device side by side, from 2's peak memory;
9. the projected end-to-end wall time of ``--profile profiles/gpu`` on this machine, with 1 GPU and with
   every GPU it has: the GPU jobs (trainings, evaluations, learned cells, each with its measured start-up)
   scheduled longest first over the GPUs, beside the LOS cells on the other cores.

``--tiny`` shrinks every size (``flowmo.tools.stage_units.TINY``) so that the whole check runs in about a minute
on 2 CPU cores; ``--cpu`` runs it on the CPU. The suite runs ``--cpu --tiny``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

import torch

from flowmo.config import REPO_ROOT
from flowmo.errors import FlowmoError
from flowmo.tools import stage_units as su

MODEL_NAMES = ("flowmo", "lewm", "rssm", "tdmpc2")


def step(summary: dict, key: str, fn):
    """Run one step of the check, recording its result or its error under ``key``."""
    t0 = time.perf_counter()
    print(f"[device_check] {key} ...", flush=True)
    try:
        summary[key] = fn()
    except Exception as e:  # a failed step is recorded, and the check goes on
        summary[key] = {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()[-2000:]}
        summary["failed"].append(key)
    summary["seconds"][key] = round(time.perf_counter() - t0, 2)
    print(f"[device_check] {key}: {time.perf_counter() - t0:.1f} s", flush=True)


def reset_peak(device):
    if device.type == "cuda":
        torch.cuda.empty_cache()
        torch.cuda.reset_peak_memory_stats(device)


def cuda_peak(device) -> float | None:
    return round(torch.cuda.max_memory_allocated(device) / 2 ** 30, 3) if device.type == "cuda" else None


def device_tests(device) -> dict:
    try:
        import pytest  # noqa: F401
    except ImportError:
        return {"skipped": "pytest is not installed"}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    if device.type == "cpu":
        env["FLOWMO_CHECK_DEVICE"] = "cpu"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
                           str(REPO_ROOT / "tests" / "test_cuda.py")], capture_output=True, text=True, env=env,
                          cwd=REPO_ROOT)
    tail = proc.stdout.strip().splitlines()[-1:] if proc.stdout.strip() else []
    if proc.returncode != 0:
        raise RuntimeError(f"device tests failed (exit {proc.returncode}): {proc.stdout[-1500:]}{proc.stderr[-500:]}")
    return {"result": " ".join(tail)}


def throughput(cfg, data, device, steps: int) -> dict:
    out = {}
    for name in MODEL_NAMES:
        for precision in ("fp32", "bf16"):
            reset_peak(device)
            r = su.unit_train_step(cfg, data, name, str(device), precision=precision, steps=steps)
            out[f"{name}/{precision}"] = {"samples_per_s": round(r["samples_per_s"], 1),
                                          "step_s": round(r["wall_s"], 4),
                                          "micro_batch": r["micro_batch"], "cuda_peak_gb": cuda_peak(device),
                                          "first_losses": [round(x, 5) for x in r["losses"]]}
    return out


def fidelity(cfg, data, device, steps: int, tmp: Path) -> dict:
    """FlowMo-WM's first ``steps`` steps in fp32 and in bf16: the logged loss curves side by side."""
    from flowmo.train import train

    curves = {}
    for precision in ("fp32", "bf16"):
        c = copy.deepcopy(cfg)
        log_every = max(1, steps // 20)
        c["train"].update(steps=steps, precision=precision, device=device.type, log_every=log_every,
                          checkpoint_every=steps * 10)
        out = tmp / f"fidelity-{precision}"
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        train("flowmo", c, Path(data) / "train", out / "flowmo.pt", out / "metrics.csv", out / "ckpt",
              log=lambda *a: None)
        wall = time.perf_counter() - t0
        with open(out / "metrics.csv") as f:
            rows = list(csv.DictReader(f))
        curves[precision] = {"wall_s": round(wall, 2), "step": [int(r["step"]) for r in rows],
                             "loss": [float(r["loss"]) for r in rows]}
    a, b = curves["fp32"]["loss"], curves["bf16"]["loss"]
    gaps = [abs(x - y) / max(abs(x), 1e-12) for x, y in zip(a, b)]
    return {"steps": steps, "curves": curves, "max_relative_gap": round(max(gaps), 4),
            "final_relative_gap": round(gaps[-1], 4),
            "side_by_side": [[s, x, y] for s, x, y in zip(curves["fp32"]["step"], a, b)]}


def repeatability(cfg, data, device, steps: int, tmp: Path) -> dict:
    """FlowMo-WM's first ``steps`` fp32 steps twice from the same seed: what varies from run to run on this
    device (on the CPU nothing: the runs are bitwise equal; on CUDA, non-deterministic kernels may differ)."""
    from flowmo.train import train

    states, losses = [], []
    for k in range(2):
        c = copy.deepcopy(cfg)
        c["train"].update(steps=steps, precision="fp32", device=device.type, log_every=1,
                          checkpoint_every=steps * 10)
        out = tmp / f"repeat-{k}"
        out.mkdir(parents=True, exist_ok=True)
        train("flowmo", c, Path(data) / "train", out / "flowmo.pt", out / "metrics.csv", out / "ckpt",
              log=lambda *a: None)
        states.append(torch.load(out / "flowmo.pt", weights_only=True)["model_state"])
        with open(out / "metrics.csv") as f:
            losses.append([float(r["loss"]) for r in csv.DictReader(f)])
    diff = max(float((states[0][k].double() - states[1][k].double()).abs().max()) for k in states[0])
    gaps = [abs(a - b) / max(abs(a), 1e-12) for a, b in zip(*losses)]
    return {"steps": steps, "bitwise_equal": diff == 0.0, "max_abs_weight_difference": diff,
            "max_relative_loss_difference": max(gaps), "losses": losses}


def evaluation(cfg, data, device) -> dict:
    out = {}
    for name in MODEL_NAMES:
        reset_peak(device)
        r = su.unit_eval_chunk(cfg, data, name, str(device))
        out[name] = {"windows_per_s": round(r["windows_per_s"], 1), "chunk_s": round(r["wall_s"], 4),
                     "chunks_in_the_stage": r["units"], "cuda_peak_gb": cuda_peak(device)}
    return out


def planning(cfg, device) -> dict:
    out = {}
    for name in MODEL_NAMES:
        reset_peak(device)
        r = su.unit_planning_decision(cfg, name, str(device))
        out[name] = {"decisions_per_s": round(r["decisions_per_s"], 3), "decision_s": round(r["wall_s"], 4),
                     "decisions_in_the_stage": r["units"], "unit": r["unit"], "cuda_peak_gb": cuda_peak(device)}
    return out


def projection(summary: dict, cfg) -> dict:
    """Every stage's projected wall time on this device, in hours, from the measured units."""
    out = {}
    if "data" in summary and "wall_s" in summary["data"]:
        out["data (both splits, measured)"] = (summary["data"]["wall_s"] + summary["data"]["test_s"]) / 3600
    steps = int(cfg["train"]["steps"])
    for name in MODEL_NAMES:
        for precision in ("fp32", "bf16"):
            r = summary.get("throughput", {}).get(f"{name}/{precision}")
            if r and "step_s" in r:
                out[f"training {name} ({precision}, {steps:,} steps)"] = r["step_s"] * steps / 3600
        r = summary.get("evaluation", {}).get(name)
        if r and "chunk_s" in r:
            out[f"evaluation, ablation and probe encoding {name}"] = r["chunk_s"] * r["chunks_in_the_stage"] / 3600
        r = summary.get("planning", {}).get(name)
        if r and "decision_s" in r:
            out[f"planning {name} (80 cells, at most)"] = r["decision_s"] * r["decisions_in_the_stage"] / 3600
    if "los" in summary and "wall_s" in summary["los"]:
        out["LOS cells (320, one process)"] = summary["los"]["wall_s"] * summary["los"]["units"] / 3600
    total = sum(v for k, v in out.items() if "bf16" not in k)
    return {"hours": {k: round(v, 3) for k, v in out.items()}, "total_fp32_hours": round(total, 2),
            "note": "one process at a time; planning cells of different methods can run side by side on one GPU"}


def startup(device) -> dict:
    """A GPU job's start-up, as each of the workflow's torch jobs pays it: a fresh Python importing torch and
    making its first tensor on the device (the CUDA context), timed from outside."""
    code = f"import torch; torch.zeros(1, device={device.type!r}).sum().item()"
    walls = []
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    return {"wall_s": round(min(walls), 3), "what": "python -c 'import torch; torch.zeros(1, device=...)'"}


def side_by_side(summary: dict, device) -> dict:
    """How many paper-size trainings fit on this device at once: each model's fp32 step peak (at the
    micro-batch ``auto`` chose with the device to itself) against the device's memory. Trainings started
    together would each size ``auto`` from a free memory the others are still filling; profiles/gpu runs them
    one at a time per GPU instead."""
    if device.type != "cuda":
        return {"note": "no CUDA peak memory on the CPU: measured on a GPU only"}
    total = torch.cuda.get_device_properties(device).total_memory / 2 ** 30
    peaks = {name: summary["throughput"][f"{name}/fp32"]["cuda_peak_gb"] for name in MODEL_NAMES}
    fits, used = 0, 0.0
    for peak in sorted(peaks.values()):
        if used + peak > total:
            break
        fits, used = fits + 1, used + peak
    return {"device_gb": round(total, 1), "training_peak_gb": peaks,
            "copies_of_each_that_fit": {name: int(total // peak) for name, peak in peaks.items() if peak},
            "of_the_four_at_once": fits, "all_four_need_gb": round(sum(peaks.values()), 1)}


def longest_first(durations: list, machines: int) -> float:
    """The makespan of jobs of these durations on ``machines`` identical ones, each job to the machine that
    frees first, longest first (as a scheduler with no better knowledge does at best)."""
    free = [0.0] * max(1, machines)
    for d in sorted(durations, reverse=True):
        i = free.index(min(free))
        free[i] += d
    return max(free)


def gpu_profile_projection(summary: dict, cfg, gpus: int) -> dict:
    """``--profile profiles/gpu`` end to end on this machine, projected in hours: the data first, then the GPU
    jobs (the four trainings; each model's evaluation, ablation and probe encoding; its 80 learned cells,
    each paying the start-up) longest first over the GPUs, beside the 320 LOS cells on the other cores; the
    tables, figures and paper after (a minute in the default run, left out)."""
    steps, up = int(cfg["train"]["steps"]), summary.get("startup", {}).get("wall_s", 0.0)
    jobs, cells = [], 2 * len(cfg["plan"]["tasks"]) * len(cfg["plan"]["flows"])
    for name in MODEL_NAMES:
        jobs.append(summary["throughput"][f"{name}/fp32"]["step_s"] * steps + up)
        ev = summary["evaluation"][name]
        jobs.append(ev["chunk_s"] * ev["chunks_in_the_stage"] + up)
        plan = summary["planning"][name]
        jobs += [plan["decision_s"] * plan["decisions_in_the_stage"] / cells + up] * cells
    cores = os.cpu_count() or 1
    los = summary["los"]["wall_s"] * summary["los"]["units"] / max(1, cores - 4)  # 4 threads: the GPU job's
    data = summary["data"]["wall_s"] + summary["data"]["test_s"]
    out = {}
    for n in sorted({1, max(1, gpus)}):
        gpu = longest_first(jobs, n)
        out[f"{n} GPU{'s' if n > 1 else ''}"] = {"hours": round((data + max(gpu, los)) / 3600, 2),
                                                "gpu_jobs_hours": round(gpu / 3600, 2)}
    return {**out, "gpu_jobs": len(jobs), "startup_s_each": up, "cores": cores,
            "los_cells_hours": round(los / 3600, 3), "data_hours": round(data / 3600, 4),
            "note": "projected from the measured units; the learned cells' decisions at their step limits "
                    "(episodes that succeed end earlier)"}


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--cpu", action="store_true", help="run on the CPU even where CUDA is available")
    ap.add_argument("--tiny", action="store_true", help="tiny sizes: a check of the check (about a minute)")
    ap.add_argument("--out", help="the JSON summary (default: $OUT/device_check.json, else "
                    "results/device_check.json)")
    ap.add_argument("--fidelity-steps", type=int, help="steps of the fp32/bf16 comparison (default 200; tiny 6)")
    ap.add_argument("--threads", type=int, help="torch threads (default: torch's)")


def main(args) -> int:
    if args.threads:
        torch.set_num_threads(args.threads)
    if not args.cpu and not torch.cuda.is_available():
        raise FlowmoError("no CUDA device here; run with --cpu (and --tiny) to check the check")
    device = torch.device("cpu" if args.cpu else "cuda")
    out = Path(args.out or (Path(os.environ["OUT"]) / "device_check.json" if os.environ.get("OUT")
                            else REPO_ROOT / "results" / "device_check.json"))
    cfg = su.load_profile(REPO_ROOT / "config" / "paper.yaml", tiny=args.tiny)
    cfg["train"]["device"] = device.type
    cfg["plan"]["device"] = device.type
    summary = {"device": torch.cuda.get_device_name(device) if device.type == "cuda" else platform.processor()
               or platform.machine(), "torch": torch.__version__, "python": platform.python_version(),
               "profile": "paper" + (" (tiny)" if args.tiny else ""), "threads": torch.get_num_threads(),
               "failed": [], "seconds": {}}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="device_check-") as tmp:
        tmp = Path(tmp)
        step(summary, "device_tests", lambda: device_tests(device))
        step(summary, "data", lambda: {**su.unit_data(cfg, tmp, "train"),
                                       "test_s": su.unit_data(cfg, tmp, "test")["wall_s"]})
        step(summary, "throughput", lambda: throughput(cfg, tmp, device, steps=3))
        step(summary, "fidelity", lambda: fidelity(cfg, tmp, device, args.fidelity_steps or (6 if args.tiny else 200),
                                                   tmp))
        step(summary, "repeatability", lambda: repeatability(cfg, tmp, device, 4 if args.tiny else 20, tmp))
        step(summary, "evaluation", lambda: evaluation(cfg, tmp, device))
        step(summary, "planning", lambda: planning(cfg, device))
        step(summary, "los", lambda: su.unit_los_cell(cfg))
        step(summary, "projection", lambda: projection(summary, cfg))
        step(summary, "startup", lambda: startup(device))
        step(summary, "side_by_side", lambda: side_by_side(summary, device))
        gpus = torch.cuda.device_count() if device.type == "cuda" else 1
        step(summary, "gpu_profile", lambda: gpu_profile_projection(summary, cfg, gpus))
    summary["total_s"] = round(time.perf_counter() - t0, 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = out.with_suffix(".json.tmp")
    tmp_out.write_text(json.dumps(summary, indent=1) + "\n")
    tmp_out.replace(out)
    print(f"[device_check] {len(summary['failed'])} failed step(s) {summary['failed']}; {summary['total_s']} s; "
          f"summary in {out}", flush=True)
    return 1 if summary["failed"] else 0
