"""The device check (`flowmo device-check`) runs end to end on CPU at tiny sizes and writes its summary, as a GPU
machine's stock Python runs it: the package read from src/, nothing installed."""

import json
import os
import subprocess
import sys

import pytest
import torch

from flowmo.config import REPO_ROOT
from flowmo.names import BOATS, FLOW_FAMILIES, MODELS, TASKS


def run(*args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT / "src"), PYTHONUNBUFFERED="1")
    env.pop("OUT", None)
    return subprocess.run([sys.executable, "-m", "flowmo", "device-check", *args], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=600)


@pytest.mark.pipeline
def test_the_device_check_runs_on_cpu_at_tiny_sizes(tmp_path):
    out = tmp_path / "check.json"
    proc = run("--cpu", "--tiny", "--out", str(out), "--threads", "1", tmp_path=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    s = json.loads(out.read_text())
    assert s["failed"] == [] and s["profile"] == "paper (tiny)"
    assert "passed" in s["device_tests"]["result"] and "failed" not in s["device_tests"]["result"]
    for name in MODELS:
        for precision in ("fp32", "bf16"):
            assert s["throughput"][f"{name}/{precision}"]["samples_per_s"] > 0
        assert s["evaluation"][name]["windows_per_s"] > 0 and s["planning"][name]["decisions_per_s"] > 0
    f = s["fidelity"]
    assert len(f["curves"]["fp32"]["loss"]) == len(f["curves"]["bf16"]["loss"]) == len(f["side_by_side"]) > 1
    assert f["curves"]["fp32"]["loss"] != f["curves"]["bf16"]["loss"], "bf16 changes the arithmetic"
    assert s["repeatability"]["bitwise_equal"], "on the CPU two runs from one seed are bitwise equal"
    hours = s["projection"]["hours"]
    assert any(k.startswith("training flowmo (fp32") for k in hours) and all(v >= 0 for v in hours.values())
    assert s["projection"]["total_fp32_hours"] > 0
    assert s["startup"]["wall_s"] > 0 and "note" in s["side_by_side"]
    one = s["gpu_profile"]["1 GPU"]
    cells = len(BOATS) * len(TASKS) * len(FLOW_FAMILIES)  # the paper's grid, per learned method
    assert s["gpu_profile"]["gpu_jobs"] == len(MODELS) * (2 + cells) and one["hours"] >= one["gpu_jobs_hours"] > 0


def test_longest_first_scheduling_of_gpu_jobs():
    from flowmo.tools.device_check import longest_first

    assert longest_first([3, 3, 2, 2, 2], 2) == 7  # longest first: 3+2+2 and 3+2 (the best split is 6)
    assert longest_first([5, 1, 1], 1) == 7 and longest_first([5, 1, 1], 3) == 5


@pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device is present")
def test_the_device_check_refuses_to_run_on_a_machine_without_cuda_unless_told_cpu(tmp_path):
    proc = run("--tiny", tmp_path=tmp_path)
    assert proc.returncode == 2 and "flowmo device-check: error: no CUDA device here; run with --cpu" in proc.stderr
