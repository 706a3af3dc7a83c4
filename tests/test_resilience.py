"""A run killed in the middle and started again completes with the same outputs as an uninterrupted run."""

import os
import signal
import subprocess
import time

from conftest import QUICK_PROFILE, snakemake, snakemake_cmd

#: Outputs compared byte for byte. Logs, benchmarks and the training curves' wall-clock columns
#: (results/models/*.metrics.csv) record time, not results, and are left out.
SKIP = ("results/logs/", "results/benchmarks/", ".snakemake", "run.out", "report.html", ".metrics.csv")


def outputs(root):
    files = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        if path.is_file() and not any(s in rel for s in SKIP) and not path.name.startswith("."):
            files[rel] = path.read_bytes()
    return files


def run_until(wd, ready, timeout=240.0):
    """Start `snakemake all`, kill its whole process group (SIGKILL) once ``ready()`` holds; True if killed."""
    proc = subprocess.Popen(snakemake_cmd(wd, "all", "--configfile", *QUICK_PROFILE), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    t0 = time.time()
    try:
        while proc.poll() is None and time.time() - t0 < timeout:
            if ready():
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                return True
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return False


def test_killed_runs_resume_to_identical_outputs(quick_workdir, tmp_path):
    wd = tmp_path / "killed"
    wd.mkdir()
    checkpoints = wd / "results" / "checkpoints"
    # 1: killed in the middle of a training (a resume checkpoint exists)
    assert run_until(wd, lambda: checkpoints.exists() and any(checkpoints.glob("*.pt"))), "no training was caught"
    assert not (wd / "results" / "plan" / "summary.csv").exists()
    # 2: started again (snakemake's lock is stale after a kill), killed in the middle of the planning grid
    snakemake(wd, "--unlock", "--configfile", *QUICK_PROFILE)
    plan = wd / "results" / "plan"
    assert run_until(wd, lambda: plan.exists() and len(list(plan.rglob("*.csv"))) >= 6), "no planning cell was caught"
    # 3: started again, to completion
    snakemake(wd, "--unlock", "--configfile", *QUICK_PROFILE)
    snakemake(wd, "all", "--rerun-incomplete", "--configfile", *QUICK_PROFILE)
    killed, clean = outputs(wd), outputs(quick_workdir)
    assert set(killed) == set(clean)
    differ = [k for k in clean if killed[k] != clean[k]]
    assert not differ, f"outputs differ after the interrupted runs: {differ}"
