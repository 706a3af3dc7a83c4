"""Lint and conventions, run by CI through the test suite: ruff, snakefmt, snakemake --lint, the conda env."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import snakemake_as_user

from flowmo.config import REPO_ROOT

BIN = Path(sys.executable).parent


def _tool(name):
    path = BIN / name
    if not path.exists():
        path = shutil.which(name)
    if not path:
        pytest.fail(f"{name} is not installed: install.sh installs it from environment.lock")
    return str(path)


def test_ruff_is_clean():
    proc = subprocess.run([_tool("ruff"), "check", "."], cwd=REPO_ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_snakefmt_is_clean():
    proc = subprocess.run([_tool("snakefmt"), "--check", "workflow"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _snakemake(workdir, *args):
    """The checkout's workflow as a user runs it (the workflow profile included), in ``workdir``."""
    return subprocess.run(snakemake_as_user(workdir, *args), capture_output=True, text=True)


@pytest.mark.pipeline
def test_snakemake_lint_reports_nothing(tmp_path):
    proc = _snakemake(tmp_path, "--lint")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "your workflow is in a good condition" in out, out


@pytest.mark.pipeline
def test_every_run_reads_the_workflow_profile_and_its_slow_timers(tmp_path):
    """`snakemake --cores 2 all` with no flag reads workflow/profiles/default, whose rate limiter wakes the
    scheduler every 10 s rather than every 1 s (docs/performance.md: the scheduler and the two cores)."""
    import yaml

    profile = REPO_ROOT / "workflow" / "profiles" / "default" / "config.yaml"
    assert yaml.safe_load(profile.read_text()) == {"max-jobs-per-timespan": "1000/10s"}
    proc = _snakemake(tmp_path, "--cores", "2", "-n", "all")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "Using workflow specific profile" in out and "profiles/default" in out, out


def test_every_rule_has_log_benchmark_and_conda():
    import re

    for smk in (REPO_ROOT / "workflow" / "rules").glob("*.smk"):
        text = smk.read_text()
        rules = re.split(r"\n\s*rule(?:\s+\w+)?:\n", text)[1:]
        for body in rules:
            if "shell:" not in body:
                continue
            for directive in ("log:", "benchmark:", "conda:"):
                assert directive in body, f"{smk.name}: a rule lacks {directive}\n{body[:300]}"


def test_the_rules_conda_env_holds_the_runtime_only():
    text = (REPO_ROOT / "workflow" / "envs" / "flowmo.yaml").read_text()
    pins = {line.strip().lstrip("- ").split("==")[0].lower() for line in text.splitlines() if "==" in line}
    assert {"torch", "snakemake", "numpy"} <= pins
    assert not pins & {"pytest", "ruff", "black", "snakefmt", "pluggy", "iniconfig"}, "development tools"


def test_conda_env_is_generated_from_the_lock():
    from flowmo.condaenv import conda_env_text

    committed = (REPO_ROOT / "workflow" / "envs" / "flowmo.yaml").read_text()
    assert committed == conda_env_text(REPO_ROOT / "environment.lock"), \
        "workflow/envs/flowmo.yaml is stale: run `flowmo conda-env`"
    assert "torch==2.13.0" in committed
