"""The workstation profile (profiles/gpu), checked on the CPU: which rules take a GPU, that Snakemake's own
scheduler then runs one GPU job at a time, and how a job picks its GPU where there are several."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import GPU_PROFILE, QUICK_PROFILE, snakemake_as_user, snakemake_env

from flowmo import device
from flowmo.config import REPO_ROOT
from flowmo.stages import STAGES

GPU_RULES = {name for name, stage in STAGES.items() if stage.device}


def torch_cuda_available() -> bool:
    import torch

    return torch.cuda.is_available()


def dry_run_jobs(text: str) -> list[tuple[str, dict]]:
    """Each job of a dry run's listing: its rule and its resources (name -> value as printed)."""
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:\n)", text):
        m = re.match(r"(?:local)?rule (\w+):\n", block)
        if not m:
            continue
        res = re.search(r"^    resources: (.*)$", block, re.M)
        pairs = dict(item.split("=", 1) for item in res.group(1).split(", ")) if res else {}
        jobs.append((m.group(1), pairs))
    return jobs


def test_the_gpu_rules_are_the_stages_that_run_torch_on_the_device():
    assert GPU_RULES == {"train", "evaluate", "ablation", "probes", "evaluate_ood", "plan_cell_learned",
                         "plan_cells_learned"}
    assert all(STAGES[name].torch for name in GPU_RULES)
    # the stages that use torch on the CPU only (data rendering, parameter counts, the architecture figure)
    assert {"generate_dataset", "count_params", "fig_architecture"} <= {n for n, s in STAGES.items() if s.torch}


@pytest.mark.pipeline
def test_the_paper_profiles_dry_run_puts_one_gpu_on_exactly_the_torch_rules(tmp_path):
    proc = subprocess.run(snakemake_as_user(tmp_path, "-n", "all", "--configfile", str(REPO_ROOT / "config" /
                                                                                     "paper.yaml"),
                                            "--profile", str(GPU_PROFILE)),
                          capture_output=True, text=True, env=snakemake_env(tmp_path), timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    jobs = dry_run_jobs(proc.stdout)
    counts = {}
    for rule, res in jobs:
        counts[rule] = counts.get(rule, 0) + 1
        if rule in GPU_RULES:
            assert res.get("gpu") == "1", f"{rule} runs torch on the device but declares {res}"
        else:
            assert "gpu" not in res, f"{rule} takes a GPU it does not use: {res}"
    # the paper's grid: four trainings and evaluations, one ablation and probe job, one evaluation of each split
    # outside the training distribution, 4 x 2 x 4 x 10 learned cells, one job each (plan.group_flows: false)
    assert {r: counts.get(r, 0) for r in sorted(GPU_RULES)} == {
        "ablation": 1, "evaluate": 4, "evaluate_ood": 2, "plan_cell_learned": 320, "plan_cells_learned": 0,
        "probes": 1, "train": 4}
    assert counts["plan_cell_los"] == 320


def metadata_jobs(workdir: Path) -> list[tuple[str, float, float]]:
    """Every job Snakemake ran in ``workdir``, from its own records (.snakemake/metadata): (rule, start time,
    end time). Snakemake keeps one record per output, all with the job's hash: the start is when that output
    was marked incomplete as the job began, the end its last write; a job spans its outputs' records."""
    jobs = {}
    for f in (workdir / ".snakemake" / "metadata").iterdir():
        m = json.loads(f.read_text())
        key = (m["rule"], m["job_hash"])
        start, end = jobs.get(key, (m["starttime"], m["endtime"]))
        jobs[key] = (min(start, m["starttime"]), max(end, m["endtime"]))
    return sorted(((rule, *span) for (rule, _), span in jobs.items()), key=lambda j: j[1])


def test_with_one_gpu_snakemake_never_runs_two_gpu_jobs_at_once(quick_workdir):
    """The quick profile's reference run went through profiles/gpu on 2 cores with its one GPU, every rule at
    its own thread count: two 1-thread trainings, or two 1-thread learned cells, would run side by side
    without the resource. With it, the GPU jobs' intervals in Snakemake's own records never overlap."""
    gpu = [j for j in metadata_jobs(quick_workdir) if j[0] in GPU_RULES]
    assert {j[0] for j in gpu} == GPU_RULES - {"plan_cells_learned"}, "every GPU rule but the grouped cells' (the " \
        "quick profile plans one learned cell a job)"
    assert sum(j[0] == "train" for j in gpu) == 4 and sum(j[0] == "plan_cell_learned" for j in gpu) >= 2
    for (rule_a, _, end_a), (rule_b, start_b, _) in zip(gpu, gpu[1:]):
        assert start_b >= end_a, f"{rule_b} started at {start_b} while {rule_a} ran until {end_a}"


def test_a_job_takes_a_free_gpu_of_its_own_where_there_are_several(tmp_path, monkeypatch):
    monkeypatch.setenv("FLOWMO_GPU_LOCKS", str(tmp_path))
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "3,5")
    held = []
    monkeypatch.setattr(device, "_held", held)
    script = ("import os, sys; sys.path.insert(0, {src!r}); from flowmo.device import claim_gpu; "
              "print(claim_gpu()); sys.stdout.flush(); sys.stdin.read()")
    env = dict(snakemake_env(tmp_path), FLOWMO_GPU_LOCKS=str(tmp_path), CUDA_VISIBLE_DEVICES="3,5")
    first = subprocess.Popen([sys.executable, "-c", script.format(src=str(REPO_ROOT / "src"))], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert first.stdout.readline().strip() == "3", "the first job takes the first GPU"
        assert device.claim_gpu() == "5", "a second job takes the other, while the first holds its lock"
        assert os.environ["CUDA_VISIBLE_DEVICES"] == "5"
    finally:
        first.communicate("")
    for f in held:
        f.close()
    held.clear()
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "3,5")
    assert device.claim_gpu() == "3", "a GPU is free again once its job has exited"
    for f in held:
        f.close()


@pytest.mark.parametrize("visible", ["", "0"])
def test_with_one_gpu_or_none_a_job_pins_nothing(monkeypatch, tmp_path, visible):
    monkeypatch.setenv("FLOWMO_GPU_LOCKS", str(tmp_path))
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", visible)
    assert device.claim_gpu() is None
    assert not list(tmp_path.iterdir())


needs_no_cuda = pytest.mark.skipif(torch_cuda_available(), reason="this machine has a CUDA device: nothing to refuse")


@needs_no_cuda
def test_a_cuda_setting_without_a_cuda_device_is_refused_naming_the_fix():
    with pytest.raises(device.DeviceError) as e:
        device.resolve_device("cuda", "train.device")
    message = str(e.value)
    assert message.startswith("train.device is 'cuda', but torch sees no CUDA device")
    assert device.cuda_fix() in message
    import torch

    # a CPU build names the CUDA build's install; a CUDA build without a GPU names the driver
    assert ("bash install.sh --gpu" in message) == (torch.version.cuda is None)
    assert device.resolve_device("auto", "train.device").type == "cpu"


@needs_no_cuda
@pytest.mark.pipeline
def test_the_gpu_profile_stops_at_its_first_torch_job_without_cuda_naming_the_fix(tmp_path):
    """On a machine without CUDA, `--profile profiles/gpu` makes the dataset (no torch on the device) and then
    stops at the training, its log naming the fix, rather than train on the CPU; FLOWMO_REQUIRE_CUDA=0 in the
    environment is the documented way past it."""
    env = {k: v for k, v in snakemake_env(tmp_path).items() if k != device.REQUIRE_CUDA_VARIABLE}
    proc = subprocess.run(snakemake_as_user(tmp_path, "results/models/flowmo.pt", "--configfile", *QUICK_PROFILE,
                                            "--profile", str(GPU_PROFILE), "--max-jobs-per-timespan", "100/1s"),
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode != 0, proc.stdout[-2000:]
    assert (tmp_path / "results" / "data" / "train" / "manifest.json").exists(), proc.stderr[-3000:]
    assert not (tmp_path / "results" / "models" / "flowmo.pt").exists()
    log = (tmp_path / "results" / "logs" / "train" / "flowmo.log").read_text()
    assert "this run was given GPUs" in log and "torch sees no CUDA device" in log, log[-2000:]
    assert f"{device.REQUIRE_CUDA_VARIABLE}=0" in log and device.cuda_fix() in log, log[-2000:]
